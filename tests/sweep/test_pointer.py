"""RFC 6901 JSON Pointer: the examples of section 5, escapes, errors, get/set/to_path."""

from __future__ import annotations

import copy

import pytest

from solver import pointer
from solver.pointer import PointerError

# RFC 6901, section 5
DOC = {"foo": ["bar", "baz"], "": 0, "a/b": 1, "c%d": 2, "e^f": 3, "g|h": 4, "i\\j": 5,
       'k"l': 6, " ": 7, "m~n": 8}
RFC_EXAMPLES = [
    ("", DOC), ("/foo", ["bar", "baz"]), ("/foo/0", "bar"), ("/", 0), ("/a~1b", 1),
    ("/c%d", 2), ("/e^f", 3), ("/g|h", 4), ("/i\\j", 5), ('/k"l', 6), ("/ ", 7), ("/m~0n", 8),
]


@pytest.mark.parametrize(("ptr", "expected"), RFC_EXAMPLES)
def test_rfc6901_examples(ptr, expected):
    assert pointer.get(DOC, ptr) == expected
    assert pointer.exists(DOC, ptr)


def test_escapes_unescape_tilde_one_before_tilde_zero():
    assert pointer.parse("/~01") == ["~1"]  # not "/": ~0 is decoded last
    assert pointer.parse("/~10") == ["/0"]
    assert pointer.parse("/a~1b/m~0n/") == ["a/b", "m~n", ""]
    assert pointer.parse("") == []
    for key in ["a/b", "m~n", "~1", "/~", "", "0"]:
        assert pointer.parse(pointer.join([key])) == [key]
    assert pointer.join(["plies", 1, "a/b"]) == "/plies/1/a~1b"
    assert pointer.escape("~/") == "~0~1" and pointer.unescape("~0~1") == "~/"


def test_to_path_gives_int_indices_for_arrays_only():
    doc = {"plies": [{"fibers": {"0": "key", "angles": [[1, 2]]}}]}
    assert pointer.to_path(doc, "/plies/0/fibers/0") == ("plies", 0, "fibers", "0")
    assert pointer.to_path(doc, "/plies/0/fibers/angles/0/1") == ("plies", 0, "fibers",
                                                                   "angles", 0, 1)
    assert pointer.get(doc, "/plies/0/fibers/angles/0/1") == 2


@pytest.mark.parametrize(("ptr", "words"), [
    ("foo", "must start with '/'"),
    ("/~2", "'~' not followed by 0 or 1"),
    ("/foo~", "'~' not followed by 0 or 1"),
    ("/foo/01", "must be an index"),
    ("/foo/-1", "must be an index"),
    ("/foo/+1", "must be an index"),
    ("/foo/-", "must be an index"),
    ("/foo/2", "has 2 items, so there is no index 2"),
    ("/foo/0/x", "is a string"),
    ("/nope", "has no member 'nope'"),
    ("/a~1b/c", "is a number"),
])
def test_errors_are_sentences_naming_the_token(ptr, words):
    with pytest.raises(PointerError) as e:
        pointer.get(DOC, ptr)
    assert words in str(e.value), str(e.value)
    assert e.value.pointer == ptr
    if ptr.startswith("/") and "~" not in ptr:
        assert not pointer.exists(DOC, ptr)


def test_error_reports_what_resolved():
    with pytest.raises(PointerError) as e:
        pointer.get({"plies": [{"fibers": {}}]}, "/plies/0/fibers/angle")
    assert e.value.resolved == ("plies", 0, "fibers") and e.value.token == 3
    assert "/plies/0/fibers has no member 'angle'" in e.value.message


def test_non_string_pointer_is_an_error():
    with pytest.raises(PointerError):
        pointer.parse(3)  # type: ignore[arg-type]


def test_set_replaces_in_place_and_needs_the_target_by_default():
    doc = copy.deepcopy(DOC)
    assert pointer.set(doc, "/foo/1", "qux") is doc
    assert doc["foo"] == ["bar", "qux"]
    pointer.set(doc, "/m~0n", 9)
    assert doc["m~n"] == 9
    with pytest.raises(PointerError):
        pointer.set(doc, "/new", 1)
    with pytest.raises(PointerError):
        pointer.set(doc, "/foo/-", 1)
    with pytest.raises(PointerError):
        pointer.set(doc, "/foo/5", 1)
    assert pointer.set(doc, "", {"whole": 1}) == {"whole": 1}


def test_set_create_adds_members_and_appends():
    doc = {"a": [1]}
    pointer.set(doc, "/b", 2, create=True)
    pointer.set(doc, "/a/-", 3, create=True)
    pointer.set(doc, "/a/2", 4, create=True)
    assert doc == {"a": [1, 3, 4], "b": 2}
    with pytest.raises(PointerError):
        pointer.set(doc, "/a/9", 1, create=True)
    with pytest.raises(PointerError):
        pointer.set(doc, "/c/d", 1, create=True)  # only the last token may be new
