"""The FastAPI application: middleware, error handlers, routers, lifespan.

Adding a router is one line in :func:`create_app`: ``app.include_router(x.router)``. A
route gets the solve service as a typed dependency (a parameter ``service: ServiceDep``,
:data:`server.common.ServiceDep`) and reads scenes with :func:`server.scenes.read_scene`.
"""

from __future__ import annotations

import collections
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

import solver

from . import docs, hops, logs
from .config import Settings
from .middleware import ApiKey, BodyLimit, HopsErrors, RequestLog
from .routers import fits, health, jobs, openapi, page, schema, simulate, sweeps
from .service import SolveService
from .sweeps import SweepService

DESCRIPTION = """Simulates the cured shape of self-morphing fiber-composite panels.

Scenes and results are wire format v1 (see `/v1/schema/scene`). Small scenes: `POST
/v1/simulate`. Larger ones: `POST /v1/jobs`, then poll `GET /v1/jobs/{id}` or follow
`GET /v1/jobs/{id}/events`, and fetch `GET /v1/jobs/{id}/result`. Results come as JSON or,
with `?format=`, as OBJ, PLY, GLB or 3DM. Parameter sweeps (`/v1/schema/sweep`): `POST
/v1/sweeps`, poll `GET /v1/sweeps/{id}`, fetch `GET /v1/sweeps/{id}/results.parquet`.
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings.from_env()
    logs.setup(settings.log_level)
    service = SolveService(settings)
    sweeper = SweepService(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        await service.start()
        sweeper.start()
        logs.event("started", workers=settings.workers, data_dir=str(settings.data_dir),
                   api_key=bool(settings.api_key), cors=list(settings.cors_origins))
        try:
            yield
        finally:
            await sweeper.stop()
            await service.stop()
            logs.event("stopped")

    # /docs is served by server.docs (Swagger UI from the package, not a CDN)
    app = FastAPI(title="morphsim", version=solver.__version__, description=DESCRIPTION,
                  lifespan=lifespan, docs_url=None)
    app.state.settings = settings
    app.state.service = service
    app.state.sweeps = sweeper
    app.state.stats = collections.Counter()

    install_error_handlers(app)

    app.include_router(health.router)
    app.include_router(schema.router)
    app.include_router(simulate.router)
    app.include_router(jobs.router)
    app.include_router(sweeps.router)
    app.include_router(fits.router)  # POST /v1/fits (docs/fit.md)
    app.include_router(hops.router)
    app.include_router(page.router)  # GET /: the web page (docs/web.md)

    openapi.install(app)
    docs.install(app)

    # middleware, the last added is the outermost: request log > CORS > API key > body limit
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    if settings.api_key:
        app.add_middleware(ApiKey, key=settings.api_key)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST", "DELETE", "OPTIONS"],
            allow_headers=["Content-Type", "X-API-Key", "Authorization"],
            expose_headers=["Content-Disposition", "Retry-After", "X-Request-ID",
                            "X-Solver-Status", "Location"],
        )
    app.add_middleware(docs.DocsAssets)  # outside the API key, like /docs
    app.add_middleware(HopsErrors)  # Hops paths: error answers in the shape Hops reads
    app.add_middleware(RequestLog)
    return app


_METHODS = ("DELETE", "GET", "HEAD", "OPTIONS", "PATCH", "POST", "PUT")


def allowed_methods(app, scope) -> list[str]:
    """Every method that some route serves at this request's path (for ``Allow``): the
    router is asked for each method in turn, so included routers count too."""
    routes = app.router.routes
    allowed = []
    for method in _METHODS:
        probe = {**scope, "type": "http", "method": method}
        if any(route.matches(probe)[0] == Match.FULL for route in routes):
            allowed.append(method)
    return allowed


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        # Starlette's 405 names the methods of the first route that matched the path only
        # (FastAPI has one route per method): name them all
        if exc.status_code == 405:
            allowed = allowed_methods(request.app, request.scope)
            if allowed:
                exc.headers = {**(exc.headers or {}), "Allow": ", ".join(allowed)}
        return await http_exception_handler(request, exc)

    @app.exception_handler(RequestValidationError)
    async def request_validation(request: Request, exc: RequestValidationError):
        # query and path parameters (the body is read by the routes themselves)
        detail = [{"loc": list(e.get("loc", ())), "msg": _sentence(e), "type": e.get("type", "")}
                  for e in exc.errors()]
        return JSONResponse({"detail": detail}, status_code=422)

    @app.exception_handler(Exception)
    async def internal_error(request: Request, exc: Exception):
        app.state.stats["internal_errors"] += 1
        rid = getattr(request.state, "request_id", None)
        logs.event("internal_error", level=40, exc_info=(type(exc), exc, exc.__traceback__),
                   method=request.method, path=request.url.path, request_id=rid)
        return JSONResponse(
            {"detail": "Internal server error; it has been logged"
                       + (f" (request {rid})." if rid else ".")},
            status_code=500,
            headers={"X-Request-ID": rid} if rid else None,
        )


def _sentence(err: dict) -> str:
    loc = [str(x) for x in err.get("loc", ()) if x not in ("query", "path")]
    msg = str(err.get("msg", "")).replace("Input should be", "must be")
    return f"{'.'.join(loc) or 'The request'} {msg}".rstrip(".") + "."
