"""Bad input -> the texts Hops shows: every message names the component input it is about
(``"Thickness[1]: must be greater than 0."``)."""

from __future__ import annotations

from solver.scene.errors import format_path

__all__ = ["HopsInputError", "detail_messages", "hops_advice", "input_label", "sentence"]


class HopsInputError(ValueError):
    """A bad input; the message starts with the input's name."""


def sentence(text: str) -> str:
    text = " ".join(str(text).split())
    return text if text.endswith((".", "!", "?")) else text + "."


def input_label(path) -> str:
    """A scene path -> the component input it came from, e.g. ``Thickness[1]``."""
    path = [p for p in path if p != "body"]
    if not path:
        return "Scene"
    head = path[0]
    if head == "surface":
        return "Outline"
    if head == "mesh":
        return "Preset"
    if head == "units":
        return "Units"
    if head == "plies" and len(path) >= 2 and isinstance(path[1], int):
        p = path[1]
        rest = path[2:]
        if not rest:
            return f"Ply {p}"
        key = rest[0]
        if key == "thickness":
            return f"Thickness[{p}]"
        if key == "shrinkage":
            return f"Shrinkage[{p}]"
        if key == "material":
            return "Material"
        if key == "fibers":
            if len(rest) >= 3 and rest[1] == "cutters" and isinstance(rest[2], int):
                return f"Cutters[{rest[2]}]"
            if len(rest) >= 3 and rest[1] == "regions" and isinstance(rest[2], int):
                if len(rest) >= 4 and rest[3] == "angle":
                    return f"Angles{{{p}}}"
                return f"Labels[{rest[2]}]"
            return f"Angles{{{p}}}"
        return f"Ply {p}"
    return str(head)


def detail_messages(detail) -> list[str]:
    """FastAPI-style detail entries (``solver.SceneError.to_detail()``) -> "Input: sentence"
    texts."""
    out = []
    for d in detail or []:
        loc = [x for x in d.get("loc", []) if x != "body"]
        msg = str(d.get("msg", "")).strip()
        prefix = format_path(loc) if loc else ""
        if prefix and msg.startswith(prefix):
            msg = msg[len(prefix):].lstrip(" :")
        text = f"{input_label(loc)}: {sentence(msg or 'is not valid')}"
        if text not in out:  # the same preset error once, not once per ply
            out.append(text)
    return out


def hops_advice(text: str) -> str:
    """Grafting a list at {0} gives {0;0}, {0;1}, ... (pixel rows), not one branch per ply:
    say how to get {0}, {1}, ... in Grasshopper."""
    return text.replace("put each in its own branch: Graft)",
                        "put each in its own branch {0}, {1}, ...: Graft, then Simplify Tree)")
