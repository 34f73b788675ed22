"""``PUT /api/network``: regroup into 1, 3 or 6 CPGs live (amosii.md §5)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from server.api.deps import MUTATION_RESPONSES, get_session, require_token, run_command
from server.schemas import Ack, NetworkPut
from server.robot_process import RobotProcess

router = APIRouter(prefix="/api", tags=["network"])


@router.put("/network", response_model=Ack, dependencies=[Depends(require_token)], responses=MUTATION_RESPONSES)
async def put_network(body: NetworkPut, session: RobotProcess = Depends(get_session)) -> Ack:
    return Ack(detail=await run_command(session, session.cmd_set_network(body.cpgs)))
