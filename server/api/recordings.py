"""``/api/recordings``: record the telemetry of every update to SQLite, download as CSV."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.responses import StreamingResponse

from server.api.deps import MUTATION_RESPONSES, require_token
from server.schemas import RecordingCreate, RecordingInfo
from server.storage import Recorder, TooManyRecordings

router = APIRouter(prefix="/api/recordings", tags=["recordings"])


def _recorder(request: Request) -> Recorder:
    return request.app.state.recorder


def _info(rec: dict[str, Any]) -> RecordingInfo:
    return RecordingInfo(**{**rec, "active": bool(rec["active"]), "csv_url": f"/api/recordings/{rec['id']}.csv"})


def _get(recorder: Recorder, rec_id: str) -> dict[str, Any]:
    rec = recorder.storage.recording(rec_id)
    if rec is None:
        raise HTTPException(404, f"no recording {rec_id!r}")
    return rec


@router.post("", status_code=201, response_model=RecordingInfo, dependencies=[Depends(require_token)],
             responses={**MUTATION_RESPONSES, 409: {"description": "as many recordings active as allowed"}})
def start(body: RecordingCreate | None = None, recorder: Recorder = Depends(_recorder)) -> RecordingInfo:
    """Start recording every controller update (optionally for ``max_duration_s`` of robot time)."""
    body = body or RecordingCreate()
    try:
        rec_id = recorder.start(body.name, body.max_duration_s)
    except TooManyRecordings as e:
        raise HTTPException(409, str(e)) from None
    return _info(_get(recorder, rec_id))


@router.get("", response_model=list[RecordingInfo])
def list_all(recorder: Recorder = Depends(_recorder)) -> list[RecordingInfo]:
    return [_info(r) for r in recorder.storage.recordings()]


@router.get("/{rec_id}.csv", response_class=StreamingResponse, responses={404: {"description": "no such recording"}})
def download(rec_id: str, recorder: Recorder = Depends(_recorder)) -> StreamingResponse:
    _get(recorder, rec_id)
    return StreamingResponse(recorder.storage.recording_csv(rec_id), media_type="text/csv",
                             headers={"Content-Disposition": f'attachment; filename="recording-{rec_id}.csv"'})


@router.get("/{rec_id}", response_model=RecordingInfo, responses={404: {"description": "no such recording"}})
def get_one(rec_id: str, recorder: Recorder = Depends(_recorder)) -> RecordingInfo:
    return _info(_get(recorder, rec_id))


@router.delete("/{rec_id}", response_model=RecordingInfo, dependencies=[Depends(require_token)],
               responses={**MUTATION_RESPONSES, 404: {"description": "no such recording"}})
def stop(rec_id: str, recorder: Recorder = Depends(_recorder)) -> RecordingInfo:
    """Stop a recording; everything recorded so far is committed and stays downloadable."""
    _get(recorder, rec_id)
    recorder.stop(rec_id)
    return _info(_get(recorder, rec_id))
