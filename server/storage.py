"""Persistence of experiments and recordings: one SQLite database in the data directory.

WAL journal, and every change is committed before the API reports it, so a crash loses
nothing already reported as saved. Recordings keep their telemetry rows in the same
database, written in batches: a batch's rows and the counts that include them are one
transaction, so ``rows`` counts exactly the rows stored, after a crash too.

One connection writes, behind a lock; every reading thread has a connection of its own,
and WAL lets it read the last commit while the writer works, so no read waits for a write.
"""

from __future__ import annotations

import collections
import contextlib
import json
import logging
import queue
import sqlite3
import threading
import time
import uuid
from pathlib import Path
from typing import Any, Iterator

from server.schemas import JobStatus

log = logging.getLogger(__name__)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS experiments (
    id TEXT PRIMARY KEY, name TEXT NOT NULL, trials INTEGER NOT NULL, seed INTEGER NOT NULL,
    settings TEXT NOT NULL, status TEXT NOT NULL, progress REAL NOT NULL, created REAL NOT NULL,
    finished REAL, error TEXT, result TEXT, figures TEXT NOT NULL DEFAULT '[]'
);
CREATE TABLE IF NOT EXISTS recordings (
    id TEXT PRIMARY KEY, name TEXT, created REAL NOT NULL, active INTEGER NOT NULL,
    header TEXT NOT NULL, rows INTEGER NOT NULL DEFAULT 0, dropped INTEGER NOT NULL DEFAULT 0,
    stopped_reason TEXT
);
CREATE TABLE IF NOT EXISTS recording_rows (
    recording_id TEXT NOT NULL, seq INTEGER NOT NULL, line TEXT NOT NULL,
    PRIMARY KEY (recording_id, seq)
);
"""


_RECORDING_COLUMNS = "id, name, created, active, rows, dropped, stopped_reason"


def new_id() -> str:
    return uuid.uuid4().hex[:12]


class Storage:
    """Thread-safe access to the database: one writing connection behind a lock, one
    reading connection per thread."""

    def __init__(self, data_dir: Path, max_bytes: int | None = None):
        """``max_bytes``: the database never grows past it (writes beyond fail as on a full disk)."""
        data_dir.mkdir(parents=True, exist_ok=True)
        self.data_dir = data_dir
        self.path = data_dir / "hexapod.sqlite3"
        # Autocommit; a change of several statements is one explicit transaction (_transaction).
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.row_factory = sqlite3.Row
        self._lock = threading.Lock()
        self._readers = threading.local()
        self._reader_connections: list[sqlite3.Connection] = []
        self._readers_lock = threading.Lock()
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            # FULL: a commit is on disk before we report it.
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(_SCHEMA)
            columns = {r["name"] for r in self._db.execute("PRAGMA table_info(recordings)")}
            for column, definition in (("dropped", "INTEGER NOT NULL DEFAULT 0"), ("stopped_reason", "TEXT")):
                if column not in columns:  # a database of an earlier version
                    self._db.execute(f"ALTER TABLE recordings ADD COLUMN {column} {definition}")
            if max_bytes is not None:
                (page_size,) = self._db.execute("PRAGMA page_size").fetchone()
                self._db.execute(f"PRAGMA max_page_count={max(1, max_bytes // page_size)}")
        self._mark_interrupted()

    def close(self) -> None:
        with self._readers_lock:
            for reader in self._reader_connections:
                reader.close()
        with self._lock:
            self._db.close()

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """The writing connection, all its statements committed together (or none)."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
                self._db.execute("COMMIT")
            except BaseException:
                if self._db.in_transaction:  # SQLite ends some on its own (a full disk)
                    self._db.execute("ROLLBACK")
                raise

    def _write(self, sql: str, params: tuple = ()) -> None:
        with self._lock:
            self._db.execute(sql, params)

    def _read(self, sql: str, params: tuple = ()) -> list[sqlite3.Row]:
        reader = getattr(self._readers, "db", None)
        if reader is None:
            reader = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, check_same_thread=False,
                                     isolation_level=None)
            reader.row_factory = sqlite3.Row
            self._readers.db = reader
            with self._readers_lock:
                self._reader_connections.append(reader)
        return reader.execute(sql, params).fetchall()

    def _mark_interrupted(self) -> None:
        """Jobs and recordings that were live when the previous server stopped."""
        with self._transaction():
            self._db.execute(
                "UPDATE experiments SET status=?, error=?, finished=? WHERE status IN (?, ?)",
                (JobStatus.INTERRUPTED.value, "the server stopped while this job ran", time.time(),
                 JobStatus.QUEUED.value, JobStatus.RUNNING.value),
            )
            self._db.execute("UPDATE recordings SET active=0, stopped_reason=? WHERE active=1",
                             ("the server stopped while it recorded",))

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

    def experiments(self, limit: int, offset: int = 0, results: bool = True) -> tuple[list[dict[str, Any]], int]:
        """A page of the experiments, newest first, and how many there are in all. Without
        ``results`` their results are neither read nor decoded (``result`` None; ``csv``
        still says whether they have a trials CSV)."""
        columns = "*" if results else (
            "id, name, trials, seed, settings, status, progress, created, finished, error, figures, "
            "NULL AS result, json_extract(result, '$.csv') AS csv")
        rows = self._read(f"SELECT {columns} FROM experiments ORDER BY created DESC LIMIT ? OFFSET ?", (limit, offset))
        (total,) = self._read("SELECT COUNT(*) FROM experiments")[0]
        return [self._experiment_dict(r) for r in rows], total

    def pending_experiments(self) -> int:
        """Jobs queued or running."""
        return self._read("SELECT COUNT(*) FROM experiments WHERE status IN (?, ?)",
                          (JobStatus.QUEUED.value, JobStatus.RUNNING.value))[0][0]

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

    def append_rows(self, batches: dict[str, list[str]], dropped: dict[str, int] | None = None) -> None:
        """Commit rows of several recordings in one transaction, their counts and the counts
        of rows they lost (``dropped``) included."""
        with self._transaction() as db:
            for rec_id, lines in batches.items():
                (start,) = db.execute("SELECT rows FROM recordings WHERE id=?", (rec_id,)).fetchone()
                db.executemany(
                    "INSERT INTO recording_rows (recording_id, seq, line) VALUES (?, ?, ?)",
                    [(rec_id, start + i, line) for i, line in enumerate(lines)],
                )
                db.execute("UPDATE recordings SET rows=? WHERE id=?", (start + len(lines), rec_id))
            for rec_id, n in (dropped or {}).items():
                db.execute("UPDATE recordings SET dropped=dropped+? WHERE id=?", (n, rec_id))

    def active_recordings(self) -> int:
        return self._read("SELECT COUNT(*) FROM recordings WHERE active=1")[0][0]

    def stop_recording(self, rec_id: str, reason: str | None = None) -> None:
        """``reason``: why it stopped by itself (None: asked to)."""
        self._write("UPDATE recordings SET active=0, stopped_reason=? WHERE id=?", (reason, rec_id))

    def recording(self, rec_id: str) -> dict[str, Any] | None:
        rows = self._read(f"SELECT {_RECORDING_COLUMNS} FROM recordings WHERE id=?", (rec_id,))
        return dict(rows[0]) if rows else None

    def recordings(self) -> list[dict[str, Any]]:
        return [dict(r) for r in self._read(
            f"SELECT {_RECORDING_COLUMNS} FROM recordings ORDER BY created")]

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


def is_full(error: sqlite3.Error) -> bool:
    """SQLITE_FULL: the disk, or the database's size limit (``max_bytes``)."""
    return getattr(error, "sqlite_errorname", "") == "SQLITE_FULL" or "full" in str(error)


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


class TooManyRecordings(Exception):
    """``POST /api/recordings`` beyond :attr:`Recorder.max_active` (409)."""


class Recorder:
    """Writes the telemetry of every update to the active recordings, off the loop.

    The session's tap only appends to a bounded queue; a writer thread formats the rows and
    commits them in batches, every :attr:`FLUSH_S`. If the writer falls behind (a slow disk,
    a loop at ``--speed max``) the queue does not grow: an update that finds it full is not
    recorded, and each active recording counts it in ``dropped``. At most
    :attr:`max_active` recordings run at once.
    """

    FLUSH_S = 0.25
    MAX_QUEUED = 4000
    """Updates waiting for the writer (at 20 Hz: 200 s; at --speed max about 5 s)."""
    MAX_ACTIVE = 16

    def __init__(self, storage: Storage, max_active: int = MAX_ACTIVE, max_queued: int = MAX_QUEUED):
        self.storage = storage
        self.max_active = max_active
        self.max_queued = max_queued
        self._rows: collections.deque = collections.deque()
        self._controls: queue.SimpleQueue = queue.SimpleQueue()
        self._dropped = 0
        """Updates not queued since the writer last counted them (tap thread; under _drop_lock)."""
        self._drop_lock = threading.Lock()
        self._start_lock = threading.Lock()
        self._active: dict[str, float | None] = {}
        """Recording id -> robot time left (None = until stopped); writer thread only."""
        self.failure: str | None = None
        """Why the last write failed ("disk full"); None once one succeeds (server health)."""
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    def tap(self, snapshot: Any) -> None:
        """Session tap: never blocks; nothing to do while nothing records."""
        if not self._active:
            return
        if len(self._rows) >= self.max_queued:
            with self._drop_lock:
                self._dropped += 1
            return
        self._rows.append(snapshot)

    def start(self, name: str | None, max_duration_s: float | None) -> str:
        with self._start_lock:
            if self.storage.active_recordings() >= self.max_active:
                raise TooManyRecordings(f"{self.max_active} recordings are active; stop one first")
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
        self._controls.put((kind, (arg, done)))
        done.wait(10.0)

    def _run(self) -> None:
        pending: dict[str, list[str]] = {}
        last_t: float | None = None
        last_flush = time.monotonic()
        while True:
            try:
                kind, arg = self._controls.get(timeout=self.FLUSH_S)
            except queue.Empty:
                kind, arg = "tick", None
            try:
                # Every update queued before a control is written before it acts.
                while self._rows:
                    last_t = self._add_row(self._rows.popleft(), last_t, pending)
                if kind != "tick":
                    self._flush(pending)
                    self._control(kind, arg[0])
                if time.monotonic() - last_flush >= self.FLUSH_S:
                    self._flush(pending)
                    last_flush = time.monotonic()
            except sqlite3.Error as e:
                self._fail(e)
                pending.clear()
            finally:
                if kind != "tick":
                    arg[1].set()
            if kind == "close":
                return

    def _control(self, kind: str, payload: Any) -> None:
        if kind == "start":
            rec_id, max_s = payload
            self._active[rec_id] = max_s
        elif kind == "stop":
            self._active.pop(payload, None)
            self.storage.stop_recording(payload)
        elif kind == "close":
            for rec_id in self._active:
                self.storage.stop_recording(rec_id)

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
        with self._drop_lock:
            dropped, self._dropped = self._dropped, 0
        if not (pending or dropped):
            return
        try:
            self.storage.append_rows(pending, {rec_id: dropped for rec_id in self._active} if dropped else None)
        finally:
            pending.clear()
        self.failure = None

    def _fail(self, error: sqlite3.Error) -> None:
        """A full disk (or a broken one): the writer goes on; the active recordings stop, each
        with the reason, and what they stored before stays readable."""
        reason = "disk full" if is_full(error) else f"storage error: {error}"
        log.error("recordings stopped: %s", reason)
        self.failure = reason
        for rec_id in list(self._active):
            try:
                self.storage.stop_recording(rec_id, f"stopped: {reason}")
            except sqlite3.Error:
                pass  # still no room: the next server start marks it stopped
        self._active.clear()
