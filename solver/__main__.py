"""Command line: ``python -m solver run scene.json -o result.json``, ``python -m solver sweep
spec.json --out DIR [--workers N | --scheduler ADDRESS]`` and ``python -m solver schema
[scene|sweep|fit]``."""

from __future__ import annotations

import argparse
import json
import os
import sys

from .scene.errors import SceneError
from .scene.schema import Scene
from .simulate import simulate


def _progress(info):
    sys.stderr.write(f"\riteration {info['iteration']:4d}  residual {info['residual']:.3e}  "
                     f"energy {info['energy']:.6e}  {info['elapsed_s']:.1f} s")
    sys.stderr.flush()


def _summary_line(res) -> str:
    s = res.summary
    return (f"{res.status}  iterations {res.iterations}  k1 {s.k1:.6g}  k2 {s.k2:.6g}  "
            f"dir1_angle {s.dir1_angle:.4g}")


def _print_errors(exc: SceneError) -> None:
    for d in exc.to_detail():
        print(f"error: {d['msg']}", file=sys.stderr)


def _write_stdout(text: str) -> bool:
    """Print ``text``; False if the reader went away (``| head``): no traceback then."""
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        # Python flushes stdout again at exit: point it at devnull so that flush is quiet
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return False
    return True


def _read_json(path: str):
    text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
    return json.loads(text)


def _run(args) -> int:
    try:
        data = _read_json(args.scene)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        print(f"error: cannot read {args.scene}: {exc}", file=sys.stderr)
        return 2
    try:
        res = simulate(data, progress=None if args.quiet else _progress)
    except SceneError as exc:
        _print_errors(exc)
        return 2
    if not args.quiet:
        sys.stderr.write("\n" + res.message + "\n")
    out = json.dumps(res.to_dict())
    piped = True
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(out)
    else:
        piped = _write_stdout(out)
    print(_summary_line(res), file=sys.stderr)
    if not piped:
        return 141  # as a process ended by SIGPIPE reports it in a shell
    return 0 if res.status == "converged" else 1


def _sweep(args) -> int:
    from .sweep import SweepError, sweep

    try:
        spec = _read_json(args.spec)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        print(f"error: cannot read {args.spec}: {exc}", file=sys.stderr)
        return 2
    try:
        res = sweep(spec, out=args.out, client=args.scheduler, workers=args.workers,
                    progress=not args.quiet)
    except SceneError as exc:
        _print_errors(exc)
        return 2
    except SweepError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted: the finished designs are in {args.out}; run the same command "
              "again to resume", file=sys.stderr)
        return 130
    counts = ", ".join(f"{n} {status}" for status, n in res.counts.items()) or "no designs"
    print(f"{res.done} of {res.total} designs ({counts}); {res.computed} solved now, "
          f"{res.skipped} found done; {res.elapsed_s:.1f} s on {res.engine} -> "
          f"{res.table_path}", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m solver", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    run = sub.add_parser("run", help="simulate a scene file")
    run.add_argument("scene", help="scene JSON (wire format v1); '-' for stdin")
    run.add_argument("-o", "--output", help="result JSON (default: stdout)")
    run.add_argument("-q", "--quiet", action="store_true",
                     help="no progress line (the summary line still goes to stderr)")
    sw = sub.add_parser("sweep", help="solve every design of a sweep spec (docs/sweep.md)")
    sw.add_argument("spec", help="sweep spec JSON; '-' for stdin")
    sw.add_argument("--out", required=True,
                    help="output folder (new or empty; the same spec's folder resumes it)")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None,
                       help="local worker processes (default: one per core; 0: this process)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run on a Dask distributed cluster, e.g. tcp://host:8786")
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sch = sub.add_parser("schema", help="print the JSON Schema of a scene (or a sweep spec, "
                                        "or a fit problem)")
    sch.add_argument("which", nargs="?", choices=("scene", "sweep", "fit"), default="scene")
    args = ap.parse_args(argv)

    if args.cmd == "schema":
        if args.which == "sweep":
            from .sweep import SweepSpec

            schema = SweepSpec.model_json_schema()
        elif args.which == "fit":
            from .fit.problem import FitProblem

            schema = FitProblem.model_json_schema()
        else:
            schema = Scene.model_json_schema()
        return 0 if _write_stdout(json.dumps(schema, indent=2)) else 141
    if args.cmd == "sweep":
        if args.workers is not None and args.workers < 0:
            ap.error("--workers must be >= 0")
        return _sweep(args)
    return _run(args)


if __name__ == "__main__":
    raise SystemExit(main())
