"""Test-suite settings: property-based tests are derandomized so that `make test` is
reproducible (the same examples on every machine and run), and a test module's ``rng`` is
reseeded per test by the test's name, so that results do not depend on which tests run
before it (``-k``, ``-x``, reordering)."""

import zlib

import numpy as np
import pytest
from hypothesis import settings

settings.register_profile("reproducible", derandomize=True, database=None)
settings.load_profile("reproducible")


@pytest.fixture(autouse=True)
def _seed_module_rng(request):
    """Reset the test module's ``rng`` to a generator seeded by the test's name."""
    mod = request.module
    if hasattr(mod, "rng"):
        name = f"{mod.__name__.rsplit('.', 1)[-1]}::{request.node.name}"
        mod.rng = np.random.default_rng(zlib.crc32(name.encode()))
