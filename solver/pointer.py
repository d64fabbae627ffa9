"""JSON Pointer (RFC 6901): the paths that sweeps (and fits) use to address a scene's fields.

A pointer is ``""`` (the whole document) or a sequence of ``/``-prefixed reference tokens,
``/plies/1/fibers/angle``. In a token ``~1`` stands for ``/`` and ``~0`` for ``~`` (so the
key ``a/b`` is written ``/a~1b``). A token addresses an object member by its key, or an
array element by its index written in decimal without leading zeros (``0``, ``7``, ``12``;
not ``01``, ``-1``, ``+1``); ``-`` names the element after the last one, which exists only
for :func:`set` with ``create=True`` (an append).

>>> doc = {"plies": [{"fibers": {"angle": 0}}, {"fibers": {"angle": 90}}]}
>>> get(doc, "/plies/1/fibers/angle")
90
>>> set(doc, "/plies/1/fibers/angle", 45)["plies"][1]["fibers"]["angle"]
45
>>> to_path(doc, "/plies/1/fibers/angle")
('plies', 1, 'fibers', 'angle')

Every failure is a :class:`PointerError` (a ``ValueError``) whose message is a sentence
naming the pointer and the token that failed; ``.resolved`` is the path (field names and
indices) that did resolve before it.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ["PointerError", "escape", "exists", "get", "join", "parse", "set", "to_path",
           "unescape"]

_INDEX = re.compile(r"0|[1-9][0-9]*")
_BAD_ESCAPE = re.compile(r"~(?![01])")


class PointerError(ValueError):
    """A pointer that is malformed or does not resolve in the document.

    ``pointer`` is the pointer as given, ``token`` the position (0-based) of the reference
    token that failed (None for a syntax error of the whole pointer), ``resolved`` the path
    to the last value that did resolve, as a tuple of keys and int indices.
    """

    def __init__(self, pointer: str, message: str, *, token: int | None = None,
                 resolved: Sequence[str | int] = ()):
        self.pointer = pointer
        self.token = token
        self.resolved = tuple(resolved)
        self.message = message
        super().__init__(message)


def escape(token: str) -> str:
    """One reference token as written in a pointer: ``~`` -> ``~0``, ``/`` -> ``~1``."""
    return token.replace("~", "~0").replace("/", "~1")


def unescape(token: str) -> str:
    """The inverse of :func:`escape` (``~1`` first, then ``~0``, as RFC 6901 section 4 says)."""
    return token.replace("~1", "/").replace("~0", "~")


def join(tokens: Iterable[str | int]) -> str:
    """The pointer of a path: ``("plies", 1, "a/b")`` -> ``"/plies/1/a~1b"``."""
    return "".join("/" + escape(str(t)) for t in tokens)


def parse(pointer: str) -> list[str]:
    """The unescaped reference tokens of ``pointer`` (``""`` -> ``[]``).

    Raises
    ------
    PointerError
        If ``pointer`` is not a string, is not empty and does not start with ``/``, or has a
        ``~`` not followed by ``0`` or ``1``.
    """
    if not isinstance(pointer, str):
        raise PointerError(str(pointer), f"A JSON Pointer must be a string, not "
                                         f"{type(pointer).__name__}.")
    if pointer == "":
        return []
    if not pointer.startswith("/"):
        raise PointerError(pointer, f"{pointer!r} is not a JSON Pointer: it must start with "
                                    "'/' (e.g. '/plies/0/thickness'), or be '' for the whole "
                                    "document.")
    raw = pointer[1:].split("/")
    for i, tok in enumerate(raw):
        if _BAD_ESCAPE.search(tok):
            raise PointerError(pointer, f"{pointer!r} is not a JSON Pointer: token {tok!r} has a "
                                        "'~' not followed by 0 or 1 (write '~0' for '~' and "
                                        "'~1' for '/').", token=i)
    return [unescape(t) for t in raw]


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, bool):
        return "a boolean"
    if value is None:
        return "null"
    if isinstance(value, (int, float)):
        return "a number"
    return f"a {type(value).__name__}"


def _step(pointer: str, parent: Any, tok: str, i: int, resolved: list, *,
          create: bool = False) -> str | int:
    """The key or index of token ``tok`` in ``parent`` (which must hold it unless ``create``)."""
    where = join(resolved) or "the document"
    if isinstance(parent, dict):
        if tok not in parent and not create:
            keys = ", ".join(map(repr, list(parent)[:12]))
            more = ", ..." if len(parent) > 12 else ""
            raise PointerError(pointer, f"{pointer!r} does not resolve: {where} has no member "
                                        f"{tok!r} (its members: {keys or 'none'}{more}).",
                               token=i, resolved=resolved)
        return tok
    if isinstance(parent, list):
        n = len(parent)
        if tok == "-" and create:
            return n
        if not _INDEX.fullmatch(tok):
            raise PointerError(pointer, f"{pointer!r} does not resolve: {where} is an array, so "
                                        f"token {tok!r} must be an index (0, 1, 2, ... without "
                                        "leading zeros).", token=i, resolved=resolved)
        k = int(tok)
        if k > n or (k == n and not create):
            raise PointerError(pointer, f"{pointer!r} does not resolve: {where} has {n} "
                                        f"item{'' if n == 1 else 's'}, so there is no index {k}.",
                               token=i, resolved=resolved)
        return k
    raise PointerError(pointer, f"{pointer!r} does not resolve: {where} is {_kind(parent)}, "
                                f"which has no member {tok!r}.", token=i, resolved=resolved)


def _walk(doc: Any, pointer: str, tokens: list[str]) -> tuple[Any, list]:
    """The value at ``tokens`` and its path (keys, int indices)."""
    node = doc
    resolved: list[str | int] = []
    for i, tok in enumerate(tokens):
        key = _step(pointer, node, tok, i, resolved)
        node = node[key]
        resolved.append(key)
    return node, resolved


def get(doc: Any, pointer: str) -> Any:
    """The value ``pointer`` refers to in ``doc`` (nested dicts and lists, as from JSON)."""
    return _walk(doc, pointer, parse(pointer))[0]


def exists(doc: Any, pointer: str) -> bool:
    """Whether ``pointer`` resolves in ``doc`` (a malformed pointer raises)."""
    tokens = parse(pointer)
    try:
        _walk(doc, pointer, tokens)
    except PointerError:
        return False
    return True


def to_path(doc: Any, pointer: str) -> tuple[str | int, ...]:
    """The path of ``pointer`` in ``doc`` as keys and int indices (what
    :class:`solver.SceneError` uses): ``"/plies/1/fibers"`` -> ``("plies", 1, "fibers")``."""
    return tuple(_walk(doc, pointer, parse(pointer))[1])


def set(doc: Any, pointer: str, value: Any, *, create: bool = False) -> Any:
    """Put ``value`` where ``pointer`` refers in ``doc``, in place; return the document.

    By default the target must exist (a replace). With ``create=True`` the last token may
    also name a new object member, or the end of an array (``-`` or the index equal to its
    length: an append), as JSON Patch's ``add`` does, except that it never shifts the
    elements of an array. The pointer ``""`` replaces the whole document: the return value
    is then ``value``.
    """
    tokens = parse(pointer)
    if not tokens:
        return value
    parent, resolved = _walk(doc, pointer, tokens[:-1])
    key = _step(pointer, parent, tokens[-1], len(tokens) - 1, resolved, create=create)
    if isinstance(parent, list) and isinstance(key, int) and key == len(parent):
        parent.append(value)
    else:
        parent[key] = value
    return doc
