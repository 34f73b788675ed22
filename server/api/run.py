"""Run control: start, pause, reset, emergency stop (latched until cleared), speed."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from server.api.deps import MUTATION_RESPONSES, get_session, require_token, run_command
from server.schemas import Ack, SpeedPut
from server.robot_process import RobotProcess

router = APIRouter(prefix="/api", tags=["run"], dependencies=[Depends(require_token)],
                   responses=MUTATION_RESPONSES)


@router.post("/start", response_model=Ack, responses={409: {"description": "e-stop latched"}})
async def start(session: RobotProcess = Depends(get_session)) -> Ack:
    return Ack(detail=await run_command(session, session.cmd_start()))


@router.post("/pause", response_model=Ack)
async def pause(session: RobotProcess = Depends(get_session)) -> Ack:
    return Ack(detail=await run_command(session, session.cmd_pause()))


@router.post("/reset", response_model=Ack)
async def reset(session: RobotProcess = Depends(get_session)) -> Ack:
    """Back to the origin with odometry cleared; periods, network, drive and damage kept."""
    return Ack(detail=await run_command(session, session.cmd_reset()))


@router.post("/estop", response_model=Ack)
async def estop(session: RobotProcess = Depends(get_session)) -> Ack:
    """Stop all motion at once and hold the posture, latched until DELETE /api/estop."""
    return Ack(detail=await run_command(session, session.cmd_estop()))


@router.delete("/estop", response_model=Ack)
async def clear_estop(session: RobotProcess = Depends(get_session)) -> Ack:
    return Ack(detail=await run_command(session, session.cmd_clear_estop()))


@router.put("/speed", response_model=Ack, responses={409: {"description": "the real robot runs in real time"}})
async def set_speed(body: SpeedPut, session: RobotProcess = Depends(get_session)) -> Ack:
    """The simulator's speed factor (null = as fast as possible); the loop re-paces at once."""
    return Ack(detail=await run_command(session, session.cmd_set_speed(body.speed)))
