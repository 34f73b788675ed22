"""Persistence of experiments and recordings: one SQLite database in the data directory.

WAL journal, and every change is committed before the API reports it, so a crash loses
nothing already reported as saved (issue 4). Recordings keep their telemetry rows in the
same database; ``rows`` counts only committed rows.
"""

from __future__ import annotations

import json
import queue
import sqlite3
import threading
import time
import uuid
from pathlib import Path
from typing import Any, Iterator

from server.schemas import JobStatus

_SCHEMA = """
CREATE TABLE IF NOT EXISTS experiments (
    id TEXT PRIMARY KEY, name TEXT NOT NULL, trials INTEGER NOT NULL, seed INTEGER NOT NULL,
    settings TEXT NOT NULL, status TEXT NOT NULL, progress REAL NOT NULL, created REAL NOT NULL,
    finished REAL, error TEXT, result TEXT, figures TEXT NOT NULL DEFAULT '[]'
);
CREATE TABLE IF NOT EXISTS recordings (
    id TEXT PRIMARY KEY, name TEXT, created REAL NOT NULL, active INTEGER NOT NULL,
    header TEXT NOT NULL, rows INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE IF NOT EXISTS recording_rows (
    recording_id TEXT NOT NULL, seq INTEGER NOT NULL, line TEXT NOT NULL,
    PRIMARY KEY (recording_id, seq)
);
"""


def new_id() -> str:
    return uuid.uuid4().hex[:12]


class Storage:
    """Thread-safe access to the database (one connection behind a lock)."""

    def __init__(self, data_dir: Path):
        data_dir.mkdir(parents=True, exist_ok=True)
        self.data_dir = data_dir
        self._db = sqlite3.connect(data_dir / "hexapod.sqlite3", check_same_thread=False, isolation_level=None)
        self._db.row_factory = sqlite3.Row
        self._lock = threading.Lock()
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            # FULL: a commit is on disk before we report it.
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(_SCHEMA)
        self._mark_interrupted()

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def _write(self, sql: str, params: tuple = ()) -> None:
        with self._lock:
            self._db.execute(sql, params)

    def _read(self, sql: str, params: tuple = ()) -> list[sqlite3.Row]:
        with self._lock:
            return self._db.execute(sql, params).fetchall()

    def _mark_interrupted(self) -> None:
        """Jobs and recordings that were live when the previous server stopped."""
        with self._lock, self._db:
            self._db.execute(
                "UPDATE experiments SET status=?, error=?, finished=? WHERE status IN (?, ?)",
                (JobStatus.INTERRUPTED.value, "the server stopped while this job ran", time.time(),
                 JobStatus.QUEUED.value, JobStatus.RUNNING.value),
            )
            self._db.execute("UPDATE recordings SET active=0 WHERE active=1")

    # --- experiments --------------------------------------------------------------------

    def create_experiment(self, name: str, trials: int, seed: int, settings: dict[str, Any]) -> str:
        job_id = new_id()
        self._write(
            "INSERT INTO experiments (id, name, trials, seed, settings, status, progress, created) "
            "VALUES (?, ?, ?, ?, ?, ?, 0, ?)",
            (job_id, name, trials, seed, json.dumps(settings), JobStatus.QUEUED.value, time.time()),
        )
        return job_id

    def update_experiment(self, job_id: str, **fields: Any) -> None:
        for key in ("result", "figures"):
            if key in fields:
                fields[key] = json.dumps(fields[key])
        if isinstance(fields.get("status"), JobStatus):
            fields["status"] = fields["status"].value
        columns = ", ".join(f"{k}=?" for k in fields)
        self._write(f"UPDATE experiments SET {columns} WHERE id=?", (*fields.values(), job_id))

    def experiment(self, job_id: str) -> dict[str, Any] | None:
        rows = self._read("SELECT * FROM experiments WHERE id=?", (job_id,))
        return self._experiment_dict(rows[0]) if rows else None

    def experiments(self) -> list[dict[str, Any]]:
        return [self._experiment_dict(r) for r in self._read("SELECT * FROM experiments ORDER BY created")]

    @staticmethod
    def _experiment_dict(row: sqlite3.Row) -> dict[str, Any]:
        d = dict(row)
        d["settings"] = json.loads(d["settings"])
        d["result"] = json.loads(d["result"]) if d["result"] else None
        d["figures"] = json.loads(d["figures"])
        return d

    # --- recordings ---------------------------------------------------------------------

    def create_recording(self, name: str | None, header: str) -> str:
        rec_id = new_id()
        self._write("INSERT INTO recordings (id, name, created, active, header) VALUES (?, ?, ?, 1, ?)",
                    (rec_id, name, time.time(), header))
        return rec_id

    def append_rows(self, batches: dict[str, list[str]]) -> None:
        """Commit rows of several recordings in one transaction, counts included."""
        with self._lock, self._db:
            for rec_id, lines in batches.items():
                (start,) = self._db.execute("SELECT rows FROM recordings WHERE id=?", (rec_id,)).fetchone()
                self._db.executemany(
                    "INSERT INTO recording_rows (recording_id, seq, line) VALUES (?, ?, ?)",
                    [(rec_id, start + i, line) for i, line in enumerate(lines)],
                )
                self._db.execute("UPDATE recordings SET rows=? WHERE id=?", (start + len(lines), rec_id))

    def stop_recording(self, rec_id: str) -> None:
        self._write("UPDATE recordings SET active=0 WHERE id=?", (rec_id,))

    def recording(self, rec_id: str) -> dict[str, Any] | None:
        rows = self._read("SELECT id, name, created, active, rows FROM recordings WHERE id=?", (rec_id,))
        return dict(rows[0]) if rows else None

    def recordings(self) -> list[dict[str, Any]]:
        return [dict(r) for r in self._read("SELECT id, name, created, active, rows FROM recordings ORDER BY created")]

    def recording_rows(self, rec_id: str, start: int, count: int) -> tuple[list[str], list[str]]:
        """The columns and the committed rows ``start`` .. ``start + count - 1`` of a recording
        (CSV lines), for reading it in bounded pages."""
        (header,) = self._read("SELECT header FROM recordings WHERE id=?", (rec_id,))[0]
        rows = self._read("SELECT line FROM recording_rows WHERE recording_id=? AND seq>=? AND seq<? ORDER BY seq",
                          (rec_id, start, start + count))
        return header.split(","), [r["line"] for r in rows]

    def recording_csv(self, rec_id: str, chunk: int = 2000) -> Iterator[str]:
        """The recording as CSV text, header first, in chunks (committed rows only)."""
        (header,) = self._read("SELECT header FROM recordings WHERE id=?", (rec_id,))[0]
        yield header + "\n"
        seq = 0
        while True:
            rows = self._read(
                "SELECT seq, line FROM recording_rows WHERE recording_id=? AND seq>=? ORDER BY seq LIMIT ?",
                (rec_id, seq, chunk),
            )
            if not rows:
                return
            yield "".join(r["line"] + "\n" for r in rows)
            seq = rows[-1]["seq"] + 1


def csv_header() -> list[str]:
    """Columns of a recording: one row per controller update (units in the names)."""
    from controller.layout import LEG_JOINT_NAMES, LEGS, MOTOR_NAMES

    cols = ["t_s", "step", "running", "estop", "connected"]
    cols += [f"u_{m}" for m in MOTOR_NAMES]
    cols += [f"q_{j}_rad" for j in LEG_JOINT_NAMES]
    cols += [f"contact_{leg}" for leg in LEGS] + [f"swing_{leg}" for leg in LEGS]
    cols += [f"damage_{leg}" for leg in LEGS]
    cols += ["x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"]
    cols += ["distance_m", "lateral_deviation_m", "heading_change_deg"]
    for i in range(6):
        cols += [f"cpg{i}_period", f"cpg{i}_synchronized", f"cpg{i}_o1", f"cpg{i}_o2"]
    return cols


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(getattr(value, "value", value))


def csv_line(s: Any) -> str:
    """One CSV row of a session Snapshot, in the order of :func:`csv_header`."""
    cells: list[Any] = [s.t, s.step, s.running, s.estop, s.connected]
    cells += [float(v) for v in s.motors]
    cells += [float(v) for v in s.joints] if s.joints is not None else [None] * 18
    cells += [bool(v) for v in s.contacts] if s.contacts is not None else [None] * 6
    cells += [bool(v) for v in s.swing]
    cells += list(s.damage.values())
    cells += [float(v) for v in s.pose] if s.pose is not None else [None] * 6
    odo = s.odometry or {}
    cells += [odo.get("distance_m"), odo.get("lateral_deviation_m"), odo.get("heading_change_deg")]
    for i in range(6):
        if i < len(s.cpgs):
            c = s.cpgs[i]
            cells += [c["period"], c["synchronized"], float(c["output"][0]), float(c["output"][1])]
        else:
            cells += [None] * 4
    return ",".join(_cell(v) for v in cells)


class Recorder:
    """Writes the telemetry of every update to the active recordings, off the loop thread.

    The loop's tap only appends to a queue; a writer thread formats and commits batches.
    """

    FLUSH_S = 0.25

    def __init__(self, storage: Storage):
        self.storage = storage
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._active: dict[str, float | None] = {}
        """Recording id -> robot time left (None = until stopped); writer thread only."""
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    def tap(self, snapshot: Any) -> None:
        """Session tap (loop thread): never blocks; nothing to do while nothing records."""
        if self._active:
            self._queue.put(("row", snapshot))

    def start(self, name: str | None, max_duration_s: float | None) -> str:
        rec_id = self.storage.create_recording(name, ",".join(csv_header()))
        self._call("start", (rec_id, max_duration_s))
        return rec_id

    def stop(self, rec_id: str) -> None:
        """Write everything queued so far, then close the recording."""
        self._call("stop", rec_id)

    def close(self) -> None:
        self._call("close", None)
        self._thread.join(5.0)

    def _call(self, kind: str, arg: Any) -> None:
        done = threading.Event()
        self._queue.put((kind, (arg, done)))
        done.wait(10.0)

    def _run(self) -> None:
        pending: dict[str, list[str]] = {}
        last_t: float | None = None
        last_flush = time.monotonic()
        while True:
            try:
                kind, arg = self._queue.get(timeout=self.FLUSH_S)
            except queue.Empty:
                kind, arg = "tick", None
            if kind == "row":
                last_t = self._add_row(arg, last_t, pending)
            elif kind != "tick":
                payload, done = arg
                self._flush(pending)
                if kind == "start":
                    rec_id, max_s = payload
                    self._active[rec_id] = max_s
                elif kind == "stop":
                    self._active.pop(payload, None)
                    self.storage.stop_recording(payload)
                done.set()
                if kind == "close":
                    for rec_id in self._active:
                        self.storage.stop_recording(rec_id)
                    return
            if time.monotonic() - last_flush >= self.FLUSH_S:
                self._flush(pending)
                last_flush = time.monotonic()

    def _add_row(self, snapshot: Any, last_t: float | None, pending: dict[str, list[str]]) -> float:
        if not self._active or snapshot.t == last_t:
            # Paused: the loop republishes the same update; record it once.
            return snapshot.t
        line = csv_line(snapshot)
        # Robot time since the previous row (a reset sets t back to 0: count nothing then).
        dt = max(0.0, snapshot.t - last_t) if last_t is not None else 0.0
        for rec_id, left in list(self._active.items()):
            pending.setdefault(rec_id, []).append(line)
            if left is not None:
                left -= dt
                self._active[rec_id] = left
                if left <= 0:
                    self._flush(pending)
                    del self._active[rec_id]
                    self.storage.stop_recording(rec_id)
        return snapshot.t

    def _flush(self, pending: dict[str, list[str]]) -> None:
        if pending:
            self.storage.append_rows(pending)
            pending.clear()
