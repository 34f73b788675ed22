"""``PUT /api/drive``: walking direction through the VRN side inputs (amosii.md §3)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from server.api.deps import MUTATION_RESPONSES, get_session, require_token, run_command
from server.schemas import Ack, DrivePut
from server.robot_process import RobotProcess

router = APIRouter(prefix="/api", tags=["drive"])


@router.put("/drive", response_model=Ack, dependencies=[Depends(require_token)], responses=MUTATION_RESPONSES)
async def put_drive(body: DrivePut, session: RobotProcess = Depends(get_session)) -> Ack:
    return Ack(detail=await run_command(session, session.cmd_set_drive(body.direction)))
