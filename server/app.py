"""The FastAPI app: REST API, WebSocket telemetry, dashboard files (docs/api.md).

The lifespan owns everything with a thread or a port: the robot session's loop, the
telemetry broadcaster, the recorder, the experiment runner and the viser server; it
starts them in that order and stops them in reverse, so nothing outlives the app.
"""

from __future__ import annotations

import contextlib
import logging
import sqlite3
from pathlib import Path
from typing import Callable

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.exception_handlers import http_exception_handler
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response
from starlette.types import Scope
from fastapi.staticfiles import StaticFiles

from server import jobs
from server.api import ROUTERS
from server.api.experiments import ExperimentRunner
from server.guard import MAX_BODY_BYTES, Guard, RedactSecrets
from server.robot_process import RobotProcess
from server.settings import Settings, is_loopback
from server.storage import Recorder, Storage, is_full
from server.ws import Telemetry
from server.ws import router as ws_router

log = logging.getLogger(__name__)

WEB_DIR = Path(__file__).resolve().parent.parent / "web"


def create_app(settings: Settings) -> FastAPI:
    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        async with contextlib.AsyncExitStack() as stack:
            redact = RedactSecrets(settings.token)
            redact.install()
            stack.callback(redact.remove)
            storage = Storage(settings.data_dir,
                              None if settings.max_db_mb is None else int(settings.max_db_mb * 1024 * 1024))
            stack.callback(storage.close)
            jobs.use_registry(settings.data_dir / "jobs")
            session = RobotProcess(settings)
            stack.callback(session.stop_loop)
            recorder = Recorder(storage)
            stack.callback(recorder.close)
            session.add_tap(recorder.tap)
            runner = ExperimentRunner(storage, settings.experiment_workers)
            stack.callback(runner.close)
            telemetry = Telemetry(session, settings.telemetry_hz)
            app.state.settings = settings
            app.state.session = session
            app.state.storage = storage
            app.state.recorder = recorder
            app.state.experiments = runner
            app.state.telemetry = telemetry
            app.state.viser_port = None
            app.state.scene = None
            session.start_loop()
            telemetry.start()
            stack.push_async_callback(telemetry.stop)
            if settings.viser_port is not None:
                from server.scene import RobotScene

                scene = RobotScene(session, settings.viser_host, settings.viser_port, settings.telemetry_hz)
                stack.callback(scene.close)
                app.state.viser_port = scene.port
                if not is_loopback(settings.viser_host):
                    log.warning("the 3D view listens on %s:%d without authentication: whoever reaches it "
                                "sees the robot (a view only; it cannot drive it)", settings.viser_host, scene.port)
                app.state.scene = scene
            log.info("serving %s backend, loop at %s Hz", session.robot_name, settings.target_wall_hz or "max")
            yield

    app = FastAPI(
        title="hexapod-cpg",
        summary="Control server of the AMOSII hexapod driven by multiple chaotic CPGs (Ren et al., IROS 2012).",
        lifespan=lifespan,
        max_body_size=MAX_BODY_BYTES,
        # Operation ids "tag-name" (cpgs-patch_cpg): what generated clients name their functions.
        generate_unique_id_function=lambda route: f"{route.tags[0]}-{route.name}" if route.tags else route.name,
    )
    app.state.settings = settings

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        # 422 naming the field: loc says where, msg what is wrong; the raw input is not echoed.
        errors = [{"loc": list(e["loc"]), "msg": e["msg"], "type": e["type"]} for e in exc.errors()]
        return JSONResponse(status_code=422, content={"detail": errors})

    @app.exception_handler(sqlite3.Error)
    async def _storage(request: Request, exc: sqlite3.Error) -> JSONResponse:
        # What is stored stays readable; what cannot be stored is refused, saying why.
        if is_full(exc):
            return JSONResponse(status_code=507, content={"detail": "the disk (or --max-db-mb) is full: nothing new "
                                                          "can be stored until space is freed"})
        log.error("storage error: %s", exc)
        return JSONResponse(status_code=503, content={"detail": f"storage error: {exc}"})

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        if exc.status_code == 400:
            # A body that cannot even be parsed: still a 422 naming where the problem is.
            return JSONResponse(status_code=422, content={"detail": [{"loc": ["body"], "msg": str(exc.detail),
                                                                      "type": "body_invalid"}]})
        return await http_exception_handler(request, exc)

    if settings.token is None:
        app.openapi = _without_auth(app.openapi)
    app.add_middleware(Guard, settings=settings, openapi=app.openapi)
    for router in ROUTERS:
        app.include_router(router)
    app.include_router(ws_router)
    if WEB_DIR.is_dir():
        app.mount("/", WebFiles(directory=WEB_DIR, html=True), name="web")
    return app


class WebFiles(StaticFiles):
    """The dashboard's files, behind every API route: a path that is neither a route nor a
    file is 404 naming the path whatever the method (StaticFiles alone answers 405 to any
    method but GET and HEAD before it looks), a file 405 to a method but GET and HEAD
    (docs/api.md, "REST": errors)."""

    async def get_response(self, path: str, scope: Scope) -> Response:
        readable = scope["method"] in ("GET", "HEAD")
        try:
            response = await super().get_response(path, scope if readable else {**scope, "method": "GET"})
        except StarletteHTTPException as exc:
            if exc.status_code != 404:
                raise
            raise StarletteHTTPException(404, f"no such path: {scope['path']}") from None
        if not readable:
            raise StarletteHTTPException(405, headers={"Allow": "GET, HEAD"})
        return response


def _without_auth(openapi: Callable[[], dict]) -> Callable[[], dict]:
    """The schema of a server without a token: no operation needs authentication or answers
    401, so it says neither (its checks and clients then agree with what the server does)."""

    def schema() -> dict:
        spec = openapi()  # FastAPI's, built once and cached: the edit is done once
        for operations in spec["paths"].values():
            for operation in operations.values():
                operation.pop("security", None)
                operation.get("responses", {}).pop("401", None)
        spec.get("components", {}).pop("securitySchemes", None)
        return spec

    return schema
