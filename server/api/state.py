"""Read-only views: health, state, config (docs/api.md)."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request

from server.api.deps import get_session
from server.cli import package_version
from server.schemas import Config, Health, State, Trajectory
from server.robot_process import RobotProcess

router = APIRouter(prefix="/api", tags=["state"])


@router.get("/health", response_model=Health, response_model_exclude_none=True)
async def health(request: Request, session: RobotProcess = Depends(get_session)) -> Health:
    link = session.link_status()  # only a backend with a link has one
    # The link's own view is current even when no update runs; else the last update's.
    connected = bool(link["connected"]) if link is not None else session.latest.connected
    reason = _degraded_reason(request, session, connected)
    return Health(status="degraded" if reason else "ok", reason=reason,
                  backend=session.robot_name, connected=connected, link=link)


def _degraded_reason(request: Request, session: RobotProcess, connected: bool) -> str | None:
    if not session.loop_alive:
        return "the control loop has stopped"
    if not connected:
        return "the robot does not answer"
    failure = request.app.state.recorder.failure
    return None if failure is None else f"recordings stopped: {failure}"


@router.get("/state", response_model=State)
async def state(session: RobotProcess = Depends(get_session)) -> State:
    return session.latest.state(session.robot_name, session.loop_summary())


@router.get("/trajectory", response_model=Trajectory)
async def trajectory(session: RobotProcess = Depends(get_session)) -> Trajectory:
    """The path since the last reset: the whole walk, evenly thinned (session.PathTrace)."""
    every, points, step = session.trajectory()
    return Trajectory(points=[[round(x, 4), round(y, 4)] for x, y in points], every_updates=every, step=step)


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
        version=package_version(),
        sim=request.app.state.session.sim_config(),
    )
