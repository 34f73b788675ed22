"""Recording storage on real SQLite (server/storage.py): the writer never holds a reader up,
its queue is bounded and what it cannot take is counted, rows and counts commit together,
and the number of active recordings is bounded (409 on the live server)."""

from __future__ import annotations

import dataclasses
import sqlite3
import threading

from live_server import LiveServer, wait_for

from server.storage import Recorder, Storage, TooManyRecordings


@dataclasses.dataclass
class FakeSnapshot:
    """The fields csv_line reads, for driving the Recorder without a robot."""

    t: float
    step: int
    running: bool = True
    estop: bool = False
    connected: bool = True
    motors: tuple = (0.0,) * 19
    joints: None = None
    contacts: None = None
    swing: tuple = (False,) * 6
    damage: dict = dataclasses.field(default_factory=lambda: dict.fromkeys(("RF", "RM", "RH", "LF", "LM", "LH")))
    pose: None = None
    odometry: None = None
    cpgs: tuple = ()


def test_reads_do_not_wait_for_the_writer(tmp_path):
    storage = Storage(tmp_path)
    rec_id = storage.create_recording("r", "t_s")
    storage.append_rows({rec_id: ["1", "2"]})
    with storage._transaction() as db:  # a write in progress, lock held
        db.execute("UPDATE recordings SET rows=99 WHERE id=?", (rec_id,))
        result = []
        reader = threading.Thread(target=lambda: result.append(storage.recording(rec_id)))
        reader.start()
        reader.join(5.0)
        assert not reader.is_alive(), "a read waited for the writer"
        assert result[0]["rows"] == 2  # the last commit, not the write in progress
    assert storage.recording(rec_id)["rows"] == 99
    storage.close()


def test_rows_and_count_commit_together_or_not_at_all(tmp_path):
    storage = Storage(tmp_path)
    rec_id = storage.create_recording("r", "t_s")
    storage.append_rows({rec_id: ["a", "b", "c"]})
    try:
        storage.append_rows({rec_id: ["d"], "no-such-recording": ["x"]})
    except TypeError:  # fetchone() of the unknown id is None: the batch fails midway
        pass
    assert storage.recording(rec_id)["rows"] == 3
    assert list(storage.recording_csv(rec_id)) == ["t_s\n", "a\nb\nc\n"]
    storage.close()


def test_a_writer_that_falls_behind_drops_and_counts_instead_of_growing(tmp_path):
    storage = Storage(tmp_path)
    recorder = Recorder(storage, max_queued=50)
    rec_id = recorder.start("slow disk", None)
    with storage._lock:  # the writer blocks on its next commit, as on a stalled disk
        for step in range(500):
            recorder.tap(FakeSnapshot(t=step * 0.05, step=step))
        assert len(recorder._rows) <= 50
    recorder.stop(rec_id)
    rec = storage.recording(rec_id)
    # Kept: at most the queue's 50 and the 50 the writer may have taken before it blocked.
    assert rec["rows"] + rec["dropped"] == 500 and rec["dropped"] >= 400
    assert len(list("".join(storage.recording_csv(rec_id)).splitlines())) == rec["rows"] + 1
    recorder.close()
    storage.close()


def test_active_recordings_are_bounded(tmp_path):
    storage = Storage(tmp_path)
    recorder = Recorder(storage, max_active=2)
    first = recorder.start("a", None)
    recorder.start("b", None)
    try:
        recorder.start("c", None)
        raise AssertionError("a third recording started")
    except TooManyRecordings:
        pass
    recorder.stop(first)
    recorder.start("c", None)
    recorder.close()
    storage.close()


def test_the_live_server_refuses_recordings_beyond_its_bound_with_409(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        started = [api.post("/api/recordings", json={"name": f"r{i}"}) for i in range(Recorder.MAX_ACTIVE)]
        assert [r.status_code for r in started] == [201] * Recorder.MAX_ACTIVE
        refused = api.post("/api/recordings", json={"name": "one too many"})
        assert refused.status_code == 409 and "stop one first" in refused.json()["detail"]
        api.post("/api/start")
        rec = started[0].json()
        assert wait_for(lambda: api.get(f"/api/recordings/{rec['id']}").json()["rows"], lambda n: n > 5, 10) > 5
        assert api.delete(f"/api/recordings/{rec['id']}").status_code == 200
        assert api.post("/api/recordings", json={"name": "now fits"}).status_code == 201
        info = api.get(f"/api/recordings/{rec['id']}").json()
        assert info["dropped"] == 0 and not info["active"]
    with sqlite3.connect(tmp_path / "hexapod.sqlite3") as db:
        (mode,) = db.execute("PRAGMA journal_mode").fetchone()
    assert mode == "wal"


def test_a_full_disk_stops_the_recordings_with_a_reason_and_the_server_goes_on(tmp_path):
    # --max-db-mb caps the database as a full disk would: SQLite answers SQLITE_FULL.
    with LiveServer(tmp_path, "--speed", "max", "--max-db-mb", "0.3") as server, server.client() as api:
        assert api.get("/api/health").json()["status"] == "ok"
        api.post("/api/start")
        rec = api.post("/api/recordings", json={"name": "until full"}).json()
        stopped = wait_for(lambda: api.get(f"/api/recordings/{rec['id']}").json(), lambda r: not r["active"], 60)
        assert stopped["active"] is False and stopped["stopped_reason"] == "stopped: disk full", stopped
        assert stopped["rows"] > 0
        health = api.get("/api/health").json()
        assert health["status"] == "degraded" and health["reason"] == "recordings stopped: disk full"
        # What was written stays readable, whole.
        assert len(api.get(stopped["csv_url"]).text.splitlines()) == stopped["rows"] + 1
        # New recordings are refused with 507 once nothing fits (a few may still squeeze in).
        answers = []
        for _ in range(20):
            answers.append(api.post("/api/recordings", json={"name": "more"}))
            if answers[-1].status_code == 507:
                break
        assert answers[-1].status_code == 507 and "full" in answers[-1].json()["detail"], [a.text for a in answers]
        # The robot never noticed.
        state = api.get("/api/state").json()
        assert state["running"] and state["loop"]["errors"] == 0
