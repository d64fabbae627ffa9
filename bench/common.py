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


def print_table(heads: list[str], cells: list[list[str]]) -> None:
    """Right-aligned columns under their headers, a dashed rule between."""
    w = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    print("  ".join(h.rjust(w[i]) for i, h in enumerate(heads)))
    print("  ".join("-" * x for x in w))
    for c in cells:
        print("  ".join(s.rjust(w[i]) for i, s in enumerate(c)))
