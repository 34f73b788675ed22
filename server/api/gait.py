"""``POST /api/gait``: every CPG to a gait's period, synchronized (amosii.md §4)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from server.api.deps import MUTATION_RESPONSES, get_session, require_token, run_command
from server.schemas import Ack, GaitPost
from server.robot_process import RobotProcess

router = APIRouter(prefix="/api", tags=["gait"])


@router.post("/gait", response_model=Ack, dependencies=[Depends(require_token)], responses=MUTATION_RESPONSES)
async def post_gait(body: GaitPost, session: RobotProcess = Depends(get_session)) -> Ack:
    return Ack(detail=await run_command(session, session.cmd_set_gait(body.gait)))
