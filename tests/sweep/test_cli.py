"""``python -m solver sweep`` and the ``run`` fixes: the summary line on stderr, a reader that
goes away (``| head``) without a traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

from solver.__main__ import main

from .helpers import grid_spec

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "setup1_bilayer_ribbon.json"


def _spec_file(tmp_path, spec) -> str:
    f = tmp_path / "spec.json"
    f.write_text(json.dumps(spec))
    return str(f)


def test_sweep_command_writes_the_table_resumes_and_refuses_another_spec(tmp_path, capsys):
    spec = grid_spec(outputs=["summary"])
    spec["vary"][0]["values"] = [0, 90]
    spec["vary"][1]["values"] = [0.1]
    f = _spec_file(tmp_path, spec)
    out = tmp_path / "out"
    assert main(["sweep", f, "--out", str(out), "--workers", "0"]) == 0
    err = capsys.readouterr().err
    assert "2/2" in err and "design" in err  # the tqdm bar
    assert "2 of 2 designs (2 converged); 2 solved now, 0 found done" in err
    assert pq.read_table(out / "results.parquet").num_rows == 2
    assert main(["sweep", f, "--out", str(out), "--workers", "0", "-q"]) == 0
    err = capsys.readouterr().err
    assert "0 solved now, 2 found done" in err and "design/s" not in err

    spec["vary"][0]["values"] = [0, 45]
    assert main(["sweep", _spec_file(tmp_path, spec), "--out", str(out), "-q"]) == 2
    assert "holds a different sweep" in capsys.readouterr().err

    spec["vary"][0]["path"] = "/plies/7/fibers/angle"
    assert main(["sweep", _spec_file(tmp_path, spec), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "error: vary[0].path: in the base scene, '/plies/7/fibers/angle' does not resolve" in err
    assert not (tmp_path / "x").exists()


def test_schema_of_a_sweep(capsys):
    assert main(["schema", "sweep"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert {"scene", "vary", "mode", "outputs"} <= set(schema["properties"])


def test_run_prints_the_summary_line_to_stderr(tmp_path, capsys):
    assert main(["run", str(EXAMPLE), "-q", "-o", str(tmp_path / "r.json")]) == 0
    err = capsys.readouterr().err
    assert err.startswith("converged  iterations ") and " k1 0.04" in err
    assert "k2 " in err and "dir1_angle " in err and "iteration    1" not in err


def test_run_into_a_closed_pipe_ends_without_a_traceback():
    """``python -m solver run x.json -q | head``: the reader leaves before the result."""
    p = subprocess.Popen([sys.executable, "-m", "solver", "run", str(EXAMPLE), "-q"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # nobody reads: the first write gets EPIPE
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert err.startswith("converged  iterations")
