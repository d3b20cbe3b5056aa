"""The station's durable state in one SQLite database (WAL): tasks, audit events, help calls, docks.

A task is committed before its submitter hears its id; every state change is
committed, with its audit event, before the station publishes what depends on
it. Started again on the same file after a ``kill -9``, the station carries on
from what is here. Task ids come from a counter kept in the same database, so
they stay unique and deterministic across restarts (``s1-0007``).
"""

from __future__ import annotations

import dataclasses
import sqlite3
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from protocol import decode, encode
from protocol.messages import Task, TaskState

from .records import DockState, Event, HelpEntry, TaskEntry

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS tasks (
    id TEXT PRIMARY KEY, seq INTEGER NOT NULL UNIQUE, task BLOB NOT NULL, state TEXT NOT NULL,
    robot TEXT, round INTEGER NOT NULL, progress REAL NOT NULL, done_subtasks INTEGER NOT NULL,
    not_before REAL NOT NULL, no_bid_rounds INTEGER NOT NULL, awarding INTEGER NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL, reason TEXT NOT NULL, client_ref TEXT NOT NULL);
CREATE UNIQUE INDEX IF NOT EXISTS tasks_client_ref ON tasks(client_ref) WHERE client_ref != '';
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT, task_id TEXT NOT NULL, t REAL NOT NULL, state TEXT NOT NULL,
    robot TEXT, round INTEGER NOT NULL, progress REAL NOT NULL, reason TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS events_task ON events(task_id, id);
CREATE TABLE IF NOT EXISTS help_calls (
    id INTEGER PRIMARY KEY AUTOINCREMENT, robot TEXT NOT NULL, reason TEXT NOT NULL, text TEXT NOT NULL,
    x REAL NOT NULL, y REAL NOT NULL, task_id TEXT, first_t REAL NOT NULL, last_t REAL NOT NULL,
    count INTEGER NOT NULL, resolved INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS docks (dock INTEGER PRIMARY KEY, robot TEXT);
CREATE TABLE IF NOT EXISTS dock_queue (pos INTEGER PRIMARY KEY, robot TEXT NOT NULL UNIQUE);
"""

#: A task's columns: its id, then its ``TaskEntry`` fields by name (the task as a msgspec blob, the state by value),
#: so a new field needs its column in ``SCHEMA``.
_FIELDS = tuple(f.name for f in dataclasses.fields(TaskEntry))
_TASK_COLUMNS = ", ".join(("id", *_FIELDS))
_EVENTS = "SELECT task_id, t, state, robot, round, progress, reason, id FROM events"


class StoreError(RuntimeError):
    """The database cannot be used (wrong station, unreadable file), with the reason."""


class Store:
    """One station's SQLite database. ``Store(":memory:")`` is a real, throw-away one for tests."""

    def __init__(self, path: str | Path, station: str, sync: str = "FULL") -> None:
        if sync.upper() not in ("FULL", "NORMAL"):
            raise StoreError(f"unknown sync mode {sync!r}: use FULL or NORMAL")
        self.path = str(path)
        self.station = station
        if self.path != ":memory:":
            try:  # a default path lies in the fleet's data directory, which may not exist yet
                Path(self.path).parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                where = Path(self.path).parent
                raise StoreError(f"cannot create {where} for station database {self.path}: {exc.strerror}") from None
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
            if self.path != ":memory:":
                self.db.execute("PRAGMA journal_mode=WAL")
            # FULL: a commit survives power loss; NORMAL (WAL): it survives a killed process.
            self.db.execute(f"PRAGMA synchronous={sync.upper()}")
            self.db.executescript(SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"cannot open station database {self.path}: {exc}") from exc
        self._lock = threading.Lock()
        self._depth = 0
        owner = self.meta("station")
        if owner is None:
            with self.transaction():
                self.set_meta("station", station)
        elif owner != station:
            raise StoreError(f"database {self.path} belongs to station {owner!r}, not {station!r}")

    # Transactions --------------------------------------------------------------
    @contextmanager
    def transaction(self) -> Iterator[None]:
        """Everything inside commits together, or not at all; nesting joins the outer one."""
        with self._lock:
            outer = self._depth == 0
            if outer:
                self.db.execute("BEGIN IMMEDIATE")
            self._depth += 1
            try:
                yield
            except BaseException:
                self._depth -= 1
                if outer:
                    self.db.execute("ROLLBACK")
                raise
            self._depth -= 1
            if outer:
                self.db.execute("COMMIT")

    def meta(self, key: str) -> str | None:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return row[0] if row else None

    def set_meta(self, key: str, value: str) -> None:
        self.db.execute("INSERT OR REPLACE INTO meta(key, value) VALUES (?, ?)", (key, value))

    # Tasks -----------------------------------------------------------------------
    def add_task(self, build: Callable[[str, int], TaskEntry], client_ref: str = "") -> tuple[TaskEntry, bool]:
        """Commit a new task whose id comes from the counter; ``build(id, seq)`` makes the entry.

        A ``client_ref`` seen before returns the task it created and ``False``, so a
        retried submission is not accepted twice.
        """
        with self.transaction():
            if client_ref:
                row = self.db.execute(
                    f"SELECT {_TASK_COLUMNS} FROM tasks WHERE client_ref = ?", (client_ref,)
                ).fetchone()
                if row:
                    return _entry(row), False
            seq = int(self.meta("task_counter") or 0) + 1
            self.set_meta("task_counter", str(seq))
            entry = build(f"{self.station}-{seq:04d}", seq)
            entry.client_ref = client_ref
            self._write(entry)
            self.append(Event(entry.id, entry.created, entry.state.value, None, 0, 0.0, entry.reason or "submitted"))
        return entry, True

    def save(self, entry: TaskEntry) -> None:
        self._write(entry)

    def _write(self, e: TaskEntry) -> None:
        values = {f: getattr(e, f) for f in _FIELDS} | {
            "task": encode(e.task), "state": e.state.value, "awarding": int(e.awarding)
        }  # fmt: skip
        marks = ",".join("?" * (1 + len(_FIELDS)))
        self.db.execute(f"INSERT OR REPLACE INTO tasks({_TASK_COLUMNS}) VALUES ({marks})", (e.id, *values.values()))

    def tasks(self) -> list[TaskEntry]:
        """Every task, in submission order."""
        return [_entry(r) for r in self.db.execute(f"SELECT {_TASK_COLUMNS} FROM tasks ORDER BY seq")]

    # Audit events ------------------------------------------------------------------
    def append(self, event: Event) -> None:
        self.db.execute(
            "INSERT INTO events(task_id, t, state, robot, round, progress, reason) VALUES (?,?,?,?,?,?,?)",
            (event.task_id, event.t, event.state, event.robot, event.round, event.progress, event.reason),
        )

    def events(self, task_id: str | None = None) -> list[Event]:
        return _events(self.db, task_id)

    # Help calls ----------------------------------------------------------------------
    def save_help(self, h: HelpEntry) -> HelpEntry:
        values = (h.robot, h.reason, h.text, h.x, h.y, h.task_id, h.first_t, h.last_t, h.count, int(h.resolved))
        if h.id:
            self.db.execute(
                "UPDATE help_calls SET robot=?, reason=?, text=?, x=?, y=?, task_id=?, first_t=?, last_t=?, "
                "count=?, resolved=? WHERE id=?",
                (*values, h.id),
            )
        else:
            cur = self.db.execute(
                "INSERT INTO help_calls(robot, reason, text, x, y, task_id, first_t, last_t, count, resolved) "
                "VALUES (?,?,?,?,?,?,?,?,?,?)",
                values,
            )
            h.id = int(cur.lastrowid)
        return h

    def help_calls(self) -> list[HelpEntry]:
        rows = self.db.execute(
            "SELECT robot, reason, text, x, y, task_id, first_t, last_t, count, resolved, id FROM help_calls "
            "ORDER BY id"
        )
        return [HelpEntry(*r[:9], bool(r[9]), r[10]) for r in rows]

    # Docks -----------------------------------------------------------------------------
    def save_docks(self, docks: DockState) -> None:
        self.db.execute("DELETE FROM docks")
        self.db.executemany("INSERT INTO docks(dock, robot) VALUES (?, ?)", list(enumerate(docks.holders)))
        self.db.execute("DELETE FROM dock_queue")
        self.db.executemany("INSERT INTO dock_queue(pos, robot) VALUES (?, ?)", list(enumerate(docks.queue)))

    def docks(self) -> DockState:
        holders = [r[0] for r in self.db.execute("SELECT robot FROM docks ORDER BY dock")]
        queue = [r[0] for r in self.db.execute("SELECT robot FROM dock_queue ORDER BY pos")]
        return DockState(holders, queue)

    def close(self) -> None:
        self.db.close()


def read_events(path: str | Path, task_id: str | None = None) -> list[Event]:
    """The audit trail of an existing database, read-only (the station may be running)."""
    if not Path(path).is_file():
        raise StoreError(f"no station database at {path}")
    try:
        db = sqlite3.connect(f"file:{Path(path).resolve()}?mode=ro", uri=True)
        try:
            return _events(db, task_id)
        finally:
            db.close()
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"cannot read station database {path}: {exc}") from None


def _events(db: sqlite3.Connection, task_id: str | None) -> list[Event]:
    """The audit trail in the order it was written, of one task or of all."""
    if task_id:
        return [Event(*r) for r in db.execute(_EVENTS + " WHERE task_id = ? ORDER BY id", (task_id,))]
    return [Event(*r) for r in db.execute(_EVENTS + " ORDER BY id")]


def _entry(row: tuple) -> TaskEntry:
    values = dict(zip(_FIELDS, row[1:], strict=True))
    values["task"] = decode(values["task"], Task, f"station database task {row[0]}")
    values["state"], values["awarding"] = TaskState(values["state"]), bool(values["awarding"])
    return TaskEntry(**values)
