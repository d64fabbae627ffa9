"""Every scene in ``examples/`` parses, simulates to a stable equilibrium and serializes.

The examples use the "preview" mesh preset, so the whole module runs in a few seconds.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import solver
from solver.scene.checks import parse_scene

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FILES = sorted(EXAMPLES.glob("*.json"))
NAMES = [p.name for p in FILES]

EXPECTED = {
    "setup1_bilayer_ribbon.json",
    "setup2_pixelized_ribbon.json",
    "setup3_frustrated_ribbon.json",
    "setup4_square_angle.json",
    "freeform_regions.json",
}


def _load(path: Path) -> dict:
    with path.open(encoding="utf-8") as f:
        return json.load(f)


@pytest.fixture(scope="module")
def results():
    """Simulate each example once and share the results between the tests."""
    return {p.name: solver.simulate(_load(p)) for p in FILES}


def test_examples_present():
    assert EXPECTED <= set(NAMES), f"missing examples: {sorted(EXPECTED - set(NAMES))}"


@pytest.mark.parametrize("name", NAMES)
def test_parses(name):
    scene = parse_scene(_load(EXAMPLES / name))
    assert scene.version == 1
    assert scene.mesh.preset == "preview"


@pytest.mark.parametrize("name", NAMES)
def test_converges_with_finite_fields(name, results):
    r = results[name]
    assert r.status == "converged", r.message
    assert r.diagnostics["stable"] is True
    n = len(r.mesh.vertices)
    assert n > 0 and len(r.mesh.rest) == n
    k1, k2 = np.asarray(r.fields.k1), np.asarray(r.fields.k2)
    assert k1.shape == k2.shape == (n,)
    for key in ("k1", "k2", "mean", "gaussian"):
        assert np.all(np.isfinite(getattr(r.fields, key))), key
    for key in ("dir1", "dir2"):
        d = np.asarray(getattr(r.fields, key))
        assert d.shape == (n, 3) and np.all(np.isfinite(d)), key
    assert np.all(np.isfinite(r.mesh.vertices))
    assert np.all(k1 >= k2 - 1e-12 * max(1.0, float(np.max(np.abs(k1))))), "k1 < k2 somewhere"
    s = r.summary
    assert all(math.isfinite(v) for v in (s.k1, s.k2, s.dir1_angle))
    assert s.k1 >= s.k2 and 0.0 <= s.dir1_angle < 180.0
    assert all(math.isfinite(v) for v in r.timing.model_dump().values())


@pytest.mark.parametrize("name", NAMES)
def test_to_dict_round_trips_json(name, results):
    d = results[name].to_dict()
    text = json.dumps(d, allow_nan=False)  # also rejects NaN / Infinity
    assert json.loads(text) == d


def test_expected_shapes(results):
    """Loose physical checks: the bilayer rolls about y, pixelization changes nothing."""
    r1 = results["setup1_bilayer_ribbon.json"]
    assert r1.summary.k1 > 0 and abs(r1.summary.k2) < 0.1 * r1.summary.k1
    # the rolling axis is y: dir1 along x (0 or 180 deg)
    assert min(r1.summary.dir1_angle, 180.0 - r1.summary.dir1_angle) < 5.0
    r2 = results["setup2_pixelized_ribbon.json"]
    assert r2.summary.k1 == pytest.approx(r1.summary.k1, rel=1e-3)
    r3 = results["setup3_frustrated_ribbon.json"]
    assert r3.summary.k1 > 0 > r3.summary.k2  # saddle-like frustrated ribbon
    rf = results["freeform_regions.json"]
    assert len(set(rf.fields.region)) == 3
