"""``/api/legs/{leg}/damage``: break and repair legs live (damage modes: docs/api.md)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from server.api.deps import MUTATION_RESPONSES, get_session, require_token, run_command
from server.schemas import Ack, DamagePut
from server.robot_process import RobotProcess

router = APIRouter(prefix="/api/legs", tags=["legs"])

_RESPONSES = {**MUTATION_RESPONSES, 404: {"description": "unknown leg"}}


@router.put("/{leg}/damage", response_model=Ack, dependencies=[Depends(require_token)], responses=_RESPONSES)
async def break_leg(leg: str, body: DamagePut, session: RobotProcess = Depends(get_session)) -> Ack:
    """Break a leg (RF, RM, RH, LF, LM, LH)."""
    return Ack(detail=await run_command(session, session.cmd_set_damage(leg, body.mode)))


@router.delete("/{leg}/damage", response_model=Ack, dependencies=[Depends(require_token)], responses=_RESPONSES)
async def repair_leg(leg: str, session: RobotProcess = Depends(get_session)) -> Ack:
    return Ack(detail=await run_command(session, session.cmd_set_damage(leg, None)))
