"""The results database: every run, generation and best program, in SQLite.

One file, ``results.sqlite``, in the output folder; query it with the sqlite3
shell. Tables:

- ``meta(key, value)``: ``schema`` (the format version) and ``handeye``;
- ``experiments(id, name, scene, kinematics, config, seed, world)``: one row
  per scene studied (``config`` is the GP configuration as JSON, ``world`` the
  hash of the simulated world the runs ran in);
- ``runs(experiment, run, seed, solved_generation, best_program, best_cost,
  first_solution, best_solution, elite_sizes, seconds)``: one row per
  finished run (``first_solution``: the lowest-cost program that reached the
  target in the generation of the first solution; ``best_solution``: the same
  in the last generation that had one);
- ``generations(experiment, run, generation, best_cost, mean_cost_top,
  best_size, mean_size_top, solved, solutions, best_program)``
  (``best_program``: the generation's lowest-cost program).

A run is written in one transaction when it finishes, so a run is either all
there or not at all; a study started again skips the runs already there.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

from handeye import __version__

SCHEMA_VERSION = 3

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS experiments (
    id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, scene TEXT NOT NULL,
    kinematics TEXT NOT NULL, config TEXT NOT NULL, seed INTEGER NOT NULL, world TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    experiment INTEGER NOT NULL REFERENCES experiments(id), run INTEGER NOT NULL,
    seed TEXT NOT NULL, solved_generation INTEGER, best_program TEXT NOT NULL,
    best_cost REAL NOT NULL, first_solution TEXT, best_solution TEXT, elite_sizes TEXT NOT NULL, seconds REAL NOT NULL,
    PRIMARY KEY (experiment, run));
CREATE TABLE IF NOT EXISTS generations (
    experiment INTEGER NOT NULL, run INTEGER NOT NULL, generation INTEGER NOT NULL,
    best_cost REAL NOT NULL, mean_cost_top REAL NOT NULL, best_size INTEGER NOT NULL,
    mean_size_top REAL NOT NULL, solved INTEGER NOT NULL, solutions INTEGER NOT NULL, best_program TEXT NOT NULL,
    PRIMARY KEY (experiment, run, generation));
"""


class DatabaseError(ValueError):
    """A database that is not ours, of another version, or corrupt."""


class Results:
    """The results database of one output folder."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self.db = sqlite3.connect(self.path, timeout=30)
            self.db.execute("PRAGMA journal_mode=WAL")
            tables = {row[0] for row in self.db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as exc:
            raise DatabaseError(f"{self.path}: not a readable SQLite database ({exc})") from None
        if tables and "meta" not in tables:
            raise DatabaseError(f"{self.path}: a SQLite database, but not a handeye results database (tables: {', '.join(sorted(tables))})")
        if "meta" in tables:
            row = self.db.execute("SELECT value FROM meta WHERE key='schema'").fetchone()
            if row is None or int(row[0]) != SCHEMA_VERSION:
                raise DatabaseError(f"{self.path}: results database of schema {row[0] if row else 'unknown'}, this version writes {SCHEMA_VERSION}; use another folder")
        with self.db:
            self.db.executescript(_SCHEMA)
            self.db.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            self.db.execute("INSERT OR REPLACE INTO meta VALUES ('handeye', ?)", (__version__,))

    def experiment(self, name: str, scene: str, kinematics: str, config: dict, seed: int, world: str = "") -> int:
        """The id of an experiment, made if new; an existing one must match exactly,
        the simulated world included (another table, image or code version is refused)."""
        blob = json.dumps(config, sort_keys=True)
        row = self.db.execute("SELECT id, scene, kinematics, config, seed, world FROM experiments WHERE name=?", (name,)).fetchone()
        if row is not None:
            if (row[1], row[2], row[3], row[4], row[5]) != (scene, kinematics, blob, seed, world):
                raise DatabaseError(f"{self.path}: experiment '{name}' was started with other settings (scene, kinematics, GP configuration, seed, or a simulated world from another table, image or version); use another folder")
            return int(row[0])
        with self.db:
            cursor = self.db.execute("INSERT INTO experiments (name, scene, kinematics, config, seed, world) VALUES (?, ?, ?, ?, ?, ?)", (name, scene, kinematics, blob, seed, world))
        return int(cursor.lastrowid)

    def finished_runs(self, experiment: int) -> set[int]:
        return {int(r[0]) for r in self.db.execute("SELECT run FROM runs WHERE experiment=?", (experiment,))}

    def add_run(self, experiment: int, run: int, record: dict) -> None:
        """Write one finished run and its generations in one transaction."""
        with self.db:
            self.db.execute(
                "INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (experiment, run, json.dumps(record["seed"]), record["solved_generation"], record["best_program"], record["best_cost"], record["first_solution"], record["best_solution"], json.dumps(record["elite_sizes"]), record["seconds"]),
            )
            self.db.executemany(
                "INSERT OR REPLACE INTO generations VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [(experiment, run, g["generation"], g["best_cost"], g["mean_cost_top"], g["best_size"], g["mean_size_top"], int(g["solved"]), g["solutions"], g.get("best_program", "")) for g in record["generations"]],
            )

    def runs(self, experiment: int) -> list[dict]:
        """Every finished run of an experiment, in run order, with its generations."""
        out = []
        for row in self.db.execute("SELECT run, seed, solved_generation, best_program, best_cost, first_solution, best_solution, elite_sizes, seconds FROM runs WHERE experiment=? ORDER BY run", (experiment,)):
            generations = [
                {"generation": g[0], "best_cost": g[1], "mean_cost_top": g[2], "best_size": g[3], "mean_size_top": g[4], "solved": bool(g[5]), "solutions": g[6], "best_program": g[7]}
                for g in self.db.execute("SELECT generation, best_cost, mean_cost_top, best_size, mean_size_top, solved, solutions, best_program FROM generations WHERE experiment=? AND run=? ORDER BY generation", (experiment, row[0]))
            ]
            out.append({"run": row[0], "seed": json.loads(row[1]), "solved_generation": row[2], "best_program": row[3], "best_cost": row[4], "first_solution": row[5], "best_solution": row[6], "elite_sizes": json.loads(row[7]), "seconds": row[8], "generations": generations})
        return out

    def close(self) -> None:
        self.db.close()
