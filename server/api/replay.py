"""Replay of recordings: read-only pages of recorded updates as frames (docs/api.md, "REST").

A recording can hold hours of updates; the dashboard reads it in bounded pages, plus one
thinned path for the trajectory, so a page never holds more than a few pages of it.
"""

from __future__ import annotations

import math

from fastapi import APIRouter, Depends, Query

from controller.layout import LEG_JOINT_NAMES, LEGS, MOTOR_NAMES
from server.api.recordings import _get, _info, _recorder
from server.schemas import ReplayPage, ReplayPath
from server.storage import Recorder

router = APIRouter(prefix="/api/recordings", tags=["recordings"])

_NOT_FOUND = {404: {"description": "no such recording"}}
#: Rows read from the database at once when scanning a whole recording.
_SCAN_ROWS = 2000


def _number(cell: str) -> float | None:
    return float(cell) if cell else None


def _flag(cell: str) -> bool | None:
    return cell == "1" if cell else None


def replay_frame(row: int, columns: dict[str, int], line: str) -> dict:
    """One CSV row of a recording (server.storage.csv_header) as a ReplayFrame dict."""
    cells = line.split(",")
    cell = lambda name: cells[columns[name]] if name in columns else ""  # noqa: E731
    cpgs = []
    for i in range(6):
        if not cell(f"cpg{i}_o1"):
            break
        period = _number(cell(f"cpg{i}_period"))
        cpgs.append({"id": i, "period": None if period is None else int(period),
                     "synchronized": _flag(cell(f"cpg{i}_synchronized")),
                     "output": [float(cell(f"cpg{i}_o1")), float(cell(f"cpg{i}_o2"))]})
    for c in cpgs:
        c["effective_period"] = cpgs[0]["period"] if c["id"] and c["synchronized"] else c["period"]
    joints = [_number(cell(f"q_{j}_rad")) for j in LEG_JOINT_NAMES]
    contacts = [_flag(cell(f"contact_{leg}")) for leg in LEGS]
    pose = [_number(cell(k)) for k in ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")]
    odometry = {k: _number(cell(k)) for k in ("distance_m", "lateral_deviation_m", "heading_change_deg")}
    return {
        "row": row, "t": float(cell("t_s")), "step": int(cell("step")),
        "running": bool(_flag(cell("running"))), "estop": bool(_flag(cell("estop"))),
        "connected": bool(_flag(cell("connected"))), "network": len(cpgs), "cpgs": cpgs,
        "motors": [float(cell(f"u_{m}")) for m in MOTOR_NAMES],
        "joints": None if None in joints else joints, "joints_measured": None not in joints,
        "contacts": None if None in contacts else contacts,
        "swing": [bool(_flag(cell(f"swing_{leg}"))) for leg in LEGS],
        "legs": {leg: cell(f"damage_{leg}") or None for leg in LEGS},
        "pose": None if None in pose else dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), pose)),
        "odometry": None if all(v is None for v in odometry.values()) else odometry,
    }


@router.get("/{rec_id}/frames", response_model=ReplayPage, responses=_NOT_FOUND)
def frames(rec_id: str, start: int = Query(0, ge=0, le=2**62, description="first row, from 0"),
           count: int = Query(500, ge=1, le=2000, description="rows in this page"),
           recorder: Recorder = Depends(_recorder)) -> ReplayPage:
    """Rows ``start`` .. ``start + count - 1`` of a recording as frames (fewer at its end)."""
    info = _info(_get(recorder, rec_id))
    header, lines = recorder.storage.recording_rows(rec_id, start, count)
    columns = {name: i for i, name in enumerate(header)}
    return ReplayPage(recording=info, start=start,
                      frames=[replay_frame(start + k, columns, line) for k, line in enumerate(lines)])


@router.get("/{rec_id}/path", response_model=ReplayPath, responses=_NOT_FOUND)
def path(rec_id: str, max_points: int = Query(2000, ge=2, le=20000), recorder: Recorder = Depends(_recorder)) -> ReplayPath:
    """The body's path over the whole recording, read in pages and thinned to ``max_points``."""
    rows = _get(recorder, rec_id)["rows"]
    every = max(1, math.ceil(rows / max_points))
    points, resets, last_step = [], [], None
    for start in range(0, rows, _SCAN_ROWS):
        header, lines = recorder.storage.recording_rows(rec_id, start, _SCAN_ROWS)
        ix, iy, istep = (header.index(k) for k in ("x_m", "y_m", "step"))
        for k, line in enumerate(lines):
            row, cells = start + k, line.split(",")
            step = int(cells[istep])
            reset = last_step is not None and step < last_step
            last_step = step
            if reset:
                resets.append(row)
            if cells[ix] and (reset or row % every == 0 or row == rows - 1):
                points.append((row, float(cells[ix]), float(cells[iy])))
    return ReplayPath(points=points, resets=resets)
