"""``/api/view3d``: settings of the embedded 3D view (docs/api.md, "3D view")."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter, Depends, HTTPException, Request, Response

from controller.layout import commands_to_joint_angles
from server.api.deps import MUTATION_RESPONSES, require_token
from server.api.recordings import _get, _recorder
from server.api.replay import replay_frame
from server.schemas import View3d, View3dReplay, View3dState
from server.storage import Recorder

router = APIRouter(prefix="/api/view3d", tags=["view3d"])

_NO_VIEW = {404: {"description": "the server runs without the 3D view (--no-viser)"}}


def _scene(request: Request):
    """The RobotScene (server.scene, imported only by servers with a 3D view)."""
    scene = request.app.state.scene
    if scene is None:
        raise HTTPException(404, "this server runs without the 3D view (--no-viser)")
    return scene


def _state(scene) -> View3dState:
    return View3dState(follow=scene.follow, replay=scene.replay_source)


@router.get("", response_model=View3dState, responses=_NO_VIEW)
def get_view(scene=Depends(_scene)) -> View3dState:
    return _state(scene)


@router.put("", response_model=View3dState, dependencies=[Depends(require_token)],
            responses={**MUTATION_RESPONSES, **_NO_VIEW})
def put_view(body: View3d, scene=Depends(_scene)) -> View3dState:
    """Camera follows the robot, or not (every viewer of the 3D view)."""
    scene.follow = body.follow
    return _state(scene)


@router.put("/replay", response_model=View3dReplay, dependencies=[Depends(require_token)],
            responses={**MUTATION_RESPONSES, 404: {"description": "no 3D view, no such recording or row"}})
def put_replay(body: View3dReplay, scene=Depends(_scene), recorder: Recorder = Depends(_recorder)) -> View3dReplay:
    """Show one recorded update as a ghost robot (the dashboard's replay); it goes when
    deleted, or 15 s after the last PUT."""
    _get(recorder, body.recording)
    header, lines = recorder.storage.recording_rows(body.recording, body.row, 1)
    if not lines:
        raise HTTPException(404, f"recording {body.recording!r} has no row {body.row}")
    frame = replay_frame(body.row, {name: i for i, name in enumerate(header)}, lines[0])
    commanded = commands_to_joint_angles(np.asarray(frame["motors"]))
    angles = commanded if frame["joints"] is None else np.append(frame["joints"], commanded[18])
    pose = frame["pose"]
    body_pose = None if pose is None else np.array([pose[k] for k in ("x", "y", "z", "roll", "pitch", "yaw")])
    scene.show_replay(angles, body_pose, source=body)
    return body


@router.delete("/replay", status_code=204, dependencies=[Depends(require_token)], responses={**MUTATION_RESPONSES, **_NO_VIEW})
def delete_replay(scene=Depends(_scene)) -> Response:
    """Hide the replay ghost: the 3D view shows the live robot alone again."""
    scene.hide_replay()
    return Response(status_code=204)
