"""The run store: one SQLite file holding every fitting run.

Per run: its whole configuration (JSON), the package version, the seed, its status; per
iteration: best and mean fitness, the best parameters (unit box and physical), wall time,
the best set's evaluation (its error, time on its joints' stops, shortest muscle lengths;
NULL in stores written before salamuscle kept it); and the optimiser's latest checkpoint.
An iteration's row and its checkpoint are written in one transaction, so a run killed at
any moment resumes from a consistent state.

Several processes may write to one store at once: the database runs in WAL mode, every
write takes the write lock up front (``BEGIN IMMEDIATE``) and waits up to a minute for it.
SQLite is the standard library's, chosen because a store must be one file a researcher
can copy, with no server.
"""

from __future__ import annotations

import json
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from salamuscle.base.errors import InputError
from salamuscle.fitting import defaults

DEFAULT_STORE = defaults.STORE
STATUSES = ("running", "stopped", "done")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    name TEXT PRIMARY KEY,
    config TEXT NOT NULL,
    version TEXT NOT NULL,
    seed INTEGER NOT NULL,
    status TEXT NOT NULL,
    created REAL NOT NULL,
    updated REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS iterations (
    run TEXT NOT NULL REFERENCES runs(name),
    iteration INTEGER NOT NULL,
    best_fitness REAL NOT NULL,
    mean_fitness REAL NOT NULL,
    best_unit TEXT NOT NULL,
    best_params TEXT NOT NULL,
    wall_s REAL NOT NULL,
    best_evaluation TEXT,
    PRIMARY KEY (run, iteration)
);
CREATE TABLE IF NOT EXISTS checkpoints (
    run TEXT PRIMARY KEY REFERENCES runs(name),
    iteration INTEGER NOT NULL,
    state BLOB NOT NULL
);
"""


@dataclass(frozen=True)
class RunRecord:
    """One run as stored; ``iterations`` done so far, ``best_*`` of the last one (None
    before the first; ``best_evaluation`` also for stores written before it was kept):
    ``best_evaluation`` holds the best set's ``error`` and, over its whole simulated run,
    ``stop_time_s`` per joint and ``shortest_muscle_length_m`` per muscle."""

    name: str
    config: dict
    version: str
    seed: int
    status: str
    created: float
    updated: float
    iterations: int
    best_fitness: float | None
    best_params: dict | None
    best_unit: list[float] | None
    best_evaluation: dict | None = None


@dataclass(frozen=True)
class History:
    """Per stored iteration: ``iteration``, ``best_fitness``, ``mean_fitness``, ``wall_s``
    (I,) and ``best_unit`` (I, D)."""

    iteration: np.ndarray
    best_fitness: np.ndarray
    mean_fitness: np.ndarray
    wall_s: np.ndarray
    best_unit: np.ndarray


class RunStore:
    """A run store at ``path`` (created with its tables if it does not exist)."""

    def __init__(self, path: str | Path = DEFAULT_STORE) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_file():
            raise InputError(f"the store {self.path} is not a file.")
        try:
            self._db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA busy_timeout=60000")
            self._db.executescript(_SCHEMA)
            columns = {row[1] for row in self._db.execute("PRAGMA table_info(iterations)")}
            if "best_evaluation" not in columns:  # a store from before it was kept
                self._db.execute("ALTER TABLE iterations ADD COLUMN best_evaluation TEXT")
        except sqlite3.DatabaseError as exc:
            raise InputError(f"{self.path} is not a salamuscle run store: {exc}.") from None

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _write(self, statements: list[tuple[str, tuple]]) -> None:
        """Run ``statements`` in one immediate transaction."""
        cursor = self._db.cursor()
        cursor.execute("BEGIN IMMEDIATE")
        try:
            for sql, args in statements:
                cursor.execute(sql, args)
        except BaseException:
            cursor.execute("ROLLBACK")
            raise
        cursor.execute("COMMIT")

    def create_run(self, name: str, config: dict, version: str, seed: int) -> None:
        """Record a new run; a name already in the store is refused."""
        if not name or any(c in name for c in "/\\\n"):
            raise InputError(f"a run name must be non-empty without slashes, got {name!r}.")
        now = time.time()
        try:
            self._write(
                [
                    (
                        "INSERT INTO runs VALUES (?, ?, ?, ?, 'running', ?, ?)",
                        (name, json.dumps(config, sort_keys=True), version, int(seed), now, now),
                    )
                ]
            )
        except sqlite3.IntegrityError:
            raise InputError(
                f"the store {self.path} already has a run named {name!r}; resume it with "
                f"--resume {name} or choose another --name."
            ) from None

    def save_iteration(
        self,
        name: str,
        iteration: int,
        best_fitness: float,
        mean_fitness: float,
        best_unit: np.ndarray,
        best_params: dict,
        wall_s: float,
        checkpoint: bytes,
        best_evaluation: dict | None = None,
    ) -> None:
        """Store one iteration's results and the optimiser state after it, atomically."""
        self._write(
            [
                (
                    "INSERT OR REPLACE INTO iterations (run, iteration, best_fitness, "
                    "mean_fitness, best_unit, best_params, wall_s, best_evaluation) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (
                        name,
                        int(iteration),
                        float(best_fitness),
                        float(mean_fitness),
                        json.dumps([float(v) for v in best_unit]),
                        json.dumps(best_params),
                        float(wall_s),
                        None if best_evaluation is None else json.dumps(best_evaluation),
                    ),
                ),
                (
                    "INSERT OR REPLACE INTO checkpoints VALUES (?, ?, ?)",
                    (name, int(iteration), sqlite3.Binary(checkpoint)),
                ),
                ("UPDATE runs SET updated = ? WHERE name = ?", (time.time(), name)),
            ]
        )

    def set_status(self, name: str, status: str) -> None:
        if status not in STATUSES:
            raise InputError(f"status must be one of {', '.join(STATUSES)}, got {status!r}.")
        self._write(
            [
                (
                    "UPDATE runs SET status = ?, updated = ? WHERE name = ?",
                    (status, time.time(), name),
                )
            ]
        )

    def names(self) -> list[str]:
        rows = self._db.execute("SELECT name FROM runs ORDER BY created, name").fetchall()
        return [r[0] for r in rows]

    def run(self, name: str) -> RunRecord:
        """The run named ``name``; an unknown name is an InputError listing the known ones."""
        row = self._db.execute(
            "SELECT name, config, version, seed, status, created, updated FROM runs WHERE name = ?",
            (name,),
        ).fetchone()
        if row is None:
            known = ", ".join(self.names()) or "none"
            raise InputError(f"no run named {name!r} in {self.path} (runs: {known}).")
        last = self._db.execute(
            "SELECT iteration, best_fitness, best_params, best_unit, best_evaluation "
            "FROM iterations WHERE run = ? ORDER BY iteration DESC LIMIT 1",
            (name,),
        ).fetchone()
        count = self._db.execute(
            "SELECT COUNT(*) FROM iterations WHERE run = ?", (name,)
        ).fetchone()[0]
        return RunRecord(
            name=row[0],
            config=json.loads(row[1]),
            version=row[2],
            seed=row[3],
            status=row[4],
            created=row[5],
            updated=row[6],
            iterations=count,
            best_fitness=None if last is None else last[1],
            best_params=None if last is None else json.loads(last[2]),
            best_unit=None if last is None else json.loads(last[3]),
            best_evaluation=None if last is None or last[4] is None else json.loads(last[4]),
        )

    def runs(self) -> list[RunRecord]:
        return [self.run(n) for n in self.names()]

    def history(self, name: str) -> History:
        self.run(name)  # refuses an unknown name
        rows = self._db.execute(
            "SELECT iteration, best_fitness, mean_fitness, wall_s, best_unit FROM iterations "
            "WHERE run = ? ORDER BY iteration",
            (name,),
        ).fetchall()
        return History(
            np.array([r[0] for r in rows], dtype=int),
            np.array([r[1] for r in rows]),
            np.array([r[2] for r in rows]),
            np.array([r[3] for r in rows]),
            np.array([json.loads(r[4]) for r in rows]).reshape(len(rows), -1),
        )

    def checkpoint(self, name: str) -> tuple[int, bytes] | None:
        """The last iteration saved and the optimiser state after it, or None."""
        row = self._db.execute(
            "SELECT iteration, state FROM checkpoints WHERE run = ?", (name,)
        ).fetchone()
        return None if row is None else (row[0], bytes(row[1]))
