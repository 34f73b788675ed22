"""``/api/cpgs``: periods and M-neuron synchronisation, live (amosii.md §1, §5)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from server.api.deps import MUTATION_RESPONSES, get_session, require_token, run_command
from server.schemas import Ack, CpgPatch, CpgState
from server.robot_process import RobotProcess

router = APIRouter(prefix="/api/cpgs", tags=["cpgs"])


@router.get("", response_model=list[CpgState])
async def list_cpgs(session: RobotProcess = Depends(get_session)) -> list[CpgState]:
    return session.latest.state(session.robot_name, session.loop_summary()).cpgs


@router.patch("/{cpg_id}", response_model=Ack, dependencies=[Depends(require_token)],
              responses={**MUTATION_RESPONSES, 404: {"description": "no such CPG"},
                         409: {"description": "synchronized on the master"}})
async def patch_cpg(cpg_id: int, body: CpgPatch, session: RobotProcess = Depends(get_session)) -> Ack:
    """Change a CPG's period (null = chaos) and/or a client's synchronisation."""
    command = session.cmd_set_cpg(cpg_id, body.period, body.sets_period, body.synchronized)
    return Ack(detail=await run_command(session, command))
