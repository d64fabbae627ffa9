"""Command line: ``python -m solver run scene.json -o result.json`` and ``python -m solver schema``."""

from __future__ import annotations

import argparse
import json
import sys

from .scene.errors import SceneError
from .scene.schema import Scene
from .simulate import simulate


def _progress(info):
    sys.stderr.write(f"\riteration {info['iteration']:4d}  residual {info['residual']:.3e}  "
                     f"energy {info['energy']:.6e}  {info['elapsed_s']:.1f} s")
    sys.stderr.flush()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m solver", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    run = sub.add_parser("run", help="simulate a scene file")
    run.add_argument("scene", help="scene JSON (wire format v1); '-' for stdin")
    run.add_argument("-o", "--output", help="result JSON (default: stdout)")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    sub.add_parser("schema", help="print the scene's JSON Schema")
    args = ap.parse_args(argv)

    if args.cmd == "schema":
        print(json.dumps(Scene.model_json_schema(), indent=2))
        return 0

    try:
        text = sys.stdin.read() if args.scene == "-" else open(args.scene, encoding="utf-8").read()
        data = json.loads(text)
    except (OSError, json.JSONDecodeError) as exc:
        print(f"error: cannot read {args.scene}: {exc}", file=sys.stderr)
        return 2
    try:
        res = simulate(data, progress=None if args.quiet else _progress)
    except SceneError as exc:
        for d in exc.to_detail():
            print(f"error: {d['msg']}", file=sys.stderr)
        return 2
    if not args.quiet:
        sys.stderr.write("\n" + res.message + "\n")
    out = json.dumps(res.to_dict())
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(out)
    else:
        print(out)
    return 0 if res.status == "converged" else 1


if __name__ == "__main__":
    raise SystemExit(main())
