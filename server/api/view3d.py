"""``/api/view3d``: settings of the embedded 3D view (docs/api.md, "3D view")."""

from __future__ import annotations

from fastapi import APIRouter, Depends, HTTPException, Request

from server.api.deps import MUTATION_RESPONSES, require_token
from server.schemas import View3d

router = APIRouter(prefix="/api/view3d", tags=["view3d"])

_NO_VIEW = {404: {"description": "the server runs without the 3D view (--no-viser)"}}


def _scene(request: Request):
    """The RobotScene (server.scene, imported only by servers with a 3D view)."""
    scene = request.app.state.scene
    if scene is None:
        raise HTTPException(404, "this server runs without the 3D view (--no-viser)")
    return scene


@router.get("", response_model=View3d, responses=_NO_VIEW)
def get_view(scene=Depends(_scene)) -> View3d:
    return View3d(follow=scene.follow)


@router.put("", response_model=View3d, dependencies=[Depends(require_token)], responses={**MUTATION_RESPONSES, **_NO_VIEW})
def put_view(body: View3d, scene=Depends(_scene)) -> View3d:
    """Camera follows the robot, or not (every viewer of the 3D view)."""
    scene.follow = body.follow
    return View3d(follow=scene.follow)
