"""``python -m server [--host H] [--port P] [--workers N] [--data-dir D] [--log-level L]``.

Defaults: 127.0.0.1:8000, one worker per core, ``./data``; every option also comes from
the environment (``MORPH_HOST``, ``MORPH_PORT``, ``MORPH_WORKERS``, ``MORPH_DATA_DIR``,
``MORPH_LOG_LEVEL``; the rest of the settings only from the environment, see
``docs/service.md``). Options given on the command line win.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m server", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--host", help="address to bind (default 127.0.0.1; MORPH_HOST)")
    ap.add_argument("--port", type=int, help="port (default 8000; MORPH_PORT)")
    ap.add_argument("--workers", type=int,
                    help="solve worker processes (default: number of cores; MORPH_WORKERS)")
    ap.add_argument("--data-dir", type=Path, help="job records and results (default ./data; "
                                                  "MORPH_DATA_DIR)")
    ap.add_argument("--log-level", choices=["debug", "info", "warning", "error"],
                    help="default info; MORPH_LOG_LEVEL")
    args = ap.parse_args(argv)

    from .config import Settings

    try:
        settings = Settings.from_env(host=args.host, port=args.port, workers=args.workers,
                                     data_dir=args.data_dir, log_level=args.log_level)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

    from .datalock import DataDirInUse, acquire

    try:  # before anything else: a second server must not touch the first one's jobs
        acquire(settings.data_dir)  # held until this process exits
    except DataDirInUse as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1

    from .service import prewarm

    prewarm(settings)  # the fork server imports the solver while we import the web stack

    import uvicorn

    from .app import create_app
    from .logs import uvicorn_log_config

    app = create_app(settings)
    config = uvicorn.Config(app, host=settings.host, port=settings.port,
                            log_config=uvicorn_log_config(settings.log_level),
                            access_log=False, timeout_graceful_shutdown=3,
                            server_header=False, proxy_headers=False)

    class Server(uvicorn.Server):
        def handle_exit(self, sig, frame):
            # end event streams and refuse new work at once, so that shutdown does not
            # wait on open SSE connections
            loop = getattr(app.state.service, "_loop", None)
            if loop is not None:
                loop.call_soon_threadsafe(app.state.service.begin_shutdown)
            super().handle_exit(sig, frame)

    Server(config).run()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
