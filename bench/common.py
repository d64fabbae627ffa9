"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

import math


def json_safe(o):
    """JSON-safe copy: NaN and infinities become null, tuples lists."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_safe(v) for v in o]
    return o
