"""Hops number text: culture-proof, exact, and the same as the Decimal-based definition.

``server.hops.protocol.number`` writes an integer mantissa and a decimal exponent, read off
``repr`` by string operations (it runs once per vertex and field of every answer). The
reference here is the definition through ``decimal.Decimal``: the shortest round-trip
digits of the double, trailing zeros moved into the exponent.
"""

from __future__ import annotations

import json
import math
from decimal import Decimal

import pytest
from hypothesis import given
from hypothesis import strategies as st

from server.hops.outputs import _vectors
from server.hops.protocol import number


def decimal_number(x: float) -> str:
    """Reference: sign, the digits of ``repr(x)`` without leading or trailing zeros, and
    the exponent that makes them ``x`` (Python's ``decimal`` module, exact)."""
    if x == 0.0:
        return "0"
    sign, digits, exp = Decimal(repr(x)).as_tuple()
    assert isinstance(exp, int)
    text = "".join(map(str, digits)).lstrip("0")
    stripped = text.rstrip("0")
    exp += len(text) - len(stripped)
    return ("-" if sign else "") + stripped + (f"E{exp}" if exp else "")


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_number_agrees_with_decimal_and_reads_back(x):
    text = number(x)
    assert text == decimal_number(x)
    assert float(text) == x  # exact, and a JSON number
    assert "." not in text and "," not in text  # no decimal separator to misread


@pytest.mark.parametrize("x, want", [(0.0123, "123E-4"), (3.0, "3"), (-0.0, "0"),
                                     (1e16, "1E16"), (1.5e-05, "15E-6"), (120.0, "12E1"),
                                     (-2.5, "-25E-1"), (5e-324, "5E-324")])
def test_number_examples(x, want):
    assert number(x) == want


@pytest.mark.parametrize("x", [math.nan, math.inf, -math.inf])
def test_number_not_finite_is_none(x):
    assert number(x) is None


@given(st.lists(st.tuples(*[st.floats(allow_nan=False, allow_infinity=False)] * 3),
                max_size=5))
def test_vectors_are_the_json_of_their_components(rows):
    warnings: list[str] = []
    got = _vectors("Dir1", [list(r) for r in rows], warnings)
    assert got == [json.dumps({"X": x, "Y": y, "Z": z}, separators=(",", ":"))
                   for x, y, z in rows]
    assert warnings == []


def test_vectors_leave_out_non_finite_with_a_warning():
    warnings: list[str] = []
    got = _vectors("Dir1", [[1.0, 0.0, 0.0], [math.nan, 0.0, 1.0], [0.0, 1.0, 0.0]], warnings)
    assert [json.loads(d) for d in got] == [{"X": 1.0, "Y": 0.0, "Z": 0.0},
                                            {"X": 0.0, "Y": 1.0, "Z": 0.0}]
    assert len(warnings) == 1 and "1 of 3" in warnings[0] and "vertices 1" in warnings[0]
