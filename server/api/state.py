"""Read-only views: health, state, config (issue 4)."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from fastapi import APIRouter, Depends, Request

from server.api.deps import get_session
from server.schemas import Config, Health, State
from server.session import RobotSession

router = APIRouter(prefix="/api", tags=["state"])


def _version() -> str:
    try:
        return version("hexapod-cpg")
    except PackageNotFoundError:
        return "0+unknown"


@router.get("/health", response_model=Health)
async def health(session: RobotSession = Depends(get_session)) -> Health:
    snapshot = session.latest
    alive = session.loop_alive
    return Health(status="ok" if alive and snapshot.connected else "degraded",
                  backend=session.robot.name, connected=snapshot.connected)


@router.get("/state", response_model=State)
async def state(session: RobotSession = Depends(get_session)) -> State:
    return session.latest.state(session.robot.name, session.stats.summary())


@router.get("/config", response_model=Config)
async def config(request: Request) -> Config:
    settings = request.app.state.settings
    return Config(
        backend=settings.backend,
        viser_port=request.app.state.viser_port,
        target_hz=settings.rate_hz,
        speed=request.app.state.session.speed,
        telemetry_hz=settings.telemetry_hz,
        token_required=settings.token is not None,
        version=_version(),
    )
