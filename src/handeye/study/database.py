"""The results database: every run, generation and best program, in SQLite.

One file, ``results.sqlite``, in the output folder, holding any number of
experiments (as an Optuna storage or an MLflow tracking folder does); query it
with the sqlite3 shell. Tables:

- ``meta(key, value)``: ``schema`` (the format version) and ``handeye``;
- ``experiments(id, name, scene, kinematics, method, config, semantics,
  perturbation, seed, world, digest)``: one row per experiment. An
  experiment is identified by everything that changes its results: the
  scene, the kinematics, the method (``gp`` or ``random``), the GP
  configuration, the semantics, the perturbation (robust evolution; ``null``
  for the paper's runs) and the seed (``digest`` is a hash of them). The
  world (the hash of the simulated world the runs ran in) must then match:
  another table, image or code version under the same settings would mix
  results silently, and is refused. ``name`` is a label (``problem1/table``).
- ``runs(experiment, run, seed, solved_generation, best_program, best_cost,
  first_solution, best_solution, elite_sizes, seconds)``: one row per
  finished run, identified by its index within the experiment
  (``first_solution``: the lowest-cost program that reached the target in
  the generation of the first solution; ``best_solution``: the same in the
  last generation that had one);
- ``generations(experiment, run, generation, best_cost, mean_cost_top,
  best_size, mean_size_top, solved, solutions, best_program)``;
- ``trials(study, key, record)``: robot trials (``study`` ``table2``, one
  row per trial, written a chunk at a time: :mod:`handeye.study.trials`) and
  finished stages of ``reproduce`` (``study`` ``stage:NAME``: the robust
  transfer, the online study, the planners, keyed by a digest of their
  settings, the record their JSON), by a key that names everything they
  depend on (JSON), so that a ``reproduce`` started again does not run them
  again.

Runs are written in one transaction each (or a chunk of whole runs in one),
so a run is either all there or not at all; an experiment started again
skips the runs already there, and ``--runs 40`` after ``--runs 20`` runs the
20 missing ones. Schema-3 databases (release 0.1) are migrated in place on
open: their experiments keep their runs and get the semantics they ran under
(:data:`handeye.semantics.PREVIOUS`).
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
from pathlib import Path

from handeye import __version__
from handeye.program import ProgramError, parse
from handeye.semantics import DEFAULT, PREVIOUS

SCHEMA_VERSION = 4

_EXPERIMENTS = """CREATE TABLE IF NOT EXISTS experiments (
    id INTEGER PRIMARY KEY, name TEXT NOT NULL, scene TEXT NOT NULL,
    kinematics TEXT NOT NULL, method TEXT NOT NULL DEFAULT 'gp', config TEXT NOT NULL,
    semantics TEXT NOT NULL, perturbation TEXT NOT NULL DEFAULT 'null', seed INTEGER NOT NULL,
    world TEXT NOT NULL, digest TEXT NOT NULL UNIQUE)"""

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
""" + _EXPERIMENTS + """;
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
CREATE TABLE IF NOT EXISTS trials (study TEXT NOT NULL, key TEXT NOT NULL, record TEXT NOT NULL, PRIMARY KEY (study, key));
"""

_RUN_COLUMNS = "run, seed, solved_generation, best_program, best_cost, first_solution, best_solution, elite_sizes, seconds"

#: each table's key columns, which name a damaged row
_KEYS = {"experiments": ("id",), "runs": ("experiment", "run"), "generations": ("experiment", "run", "generation"), "trials": ("study", "key"), "meta": ("key",)}


class DatabaseError(ValueError):
    """A database that is not ours, of another version, or corrupt."""


def settings_digest(scene: str, kinematics: str, method: str, config: dict, semantics: dict, perturbation: dict | None, seed: int) -> str:
    blob = json.dumps({"scene": scene, "kinematics": kinematics, "method": method, "config": config, "semantics": semantics, "perturbation": perturbation, "seed": seed}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _digest(settings: dict) -> str:
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


class Results:
    """The results database of one output folder."""

    def __init__(self, path: str | Path, read_only: bool = False):
        """Open (or make) the database at ``path``. ``read_only``: open an existing one for reading alone
        (``handeye results``): nothing in the file is changed, not even a missing table made or the schema
        migrated; an empty file or one without the tables of this version is refused. A file that is
        refused is left as it was: nothing is written before it is known to be ours."""
        self.path = Path(path)
        try:
            self._open(read_only)
        except BaseException:
            if hasattr(self, "db"):
                self.db.close()
            raise

    def _open(self, read_only: bool) -> None:
        if not read_only:
            self._check_writable()
        try:
            self.db = self._connect_read_only() if read_only else sqlite3.connect(self.path, timeout=30)
            tables = {row[0] for row in self.db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if tables:
                check = self.db.execute("PRAGMA quick_check").fetchall()
                if [tuple(r) for r in check] != [("ok",)]:
                    raise DatabaseError(f"{self.path}: the database is damaged (SQLite's integrity check: {check[0][0]}); restore it from a copy or start a new folder")
        except sqlite3.DatabaseError as exc:
            raise DatabaseError(f"{self.path}: not a readable SQLite database ({exc})") from None
        if tables and "meta" not in tables:
            raise DatabaseError(f"{self.path}: a SQLite database, but not a handeye results database (tables: {', '.join(sorted(tables))})")
        if read_only and not tables:
            raise DatabaseError(f"{self.path}: an empty database: no experiment has been written to it")
        version = None
        if "meta" in tables:
            rows = self._fetch("meta", "SELECT value FROM meta WHERE key='schema'")
            version = str(rows[0][0]) if rows else "unknown"
            if version == "3" and read_only:
                raise DatabaseError(f"{self.path}: a schema-3 database (release 0.1); run an experiment on its folder once to migrate it, its runs kept")
            if version not in ("3", str(SCHEMA_VERSION)):
                raise DatabaseError(f"{self.path}: results database of schema {version}, this version reads 3 and {SCHEMA_VERSION}; use another folder")
        if read_only:
            missing = sorted({"meta", "experiments", "runs", "generations", "trials"} - tables)
            if missing:
                raise DatabaseError(f"{self.path}: a damaged results database: its table(s) {', '.join(missing)} are missing; restore it from a copy or start a new folder")
            return
        try:  # ours, or a new file: only now is anything written
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")  # WAL: a commit survives a crash of the program, not of the machine
            if version == "3":
                self._migrate_from_3()
            with self.db:
                self.db.executescript(_SCHEMA)
                self.db.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
                self.db.execute("INSERT OR IGNORE INTO meta VALUES ('handeye', ?)", (__version__,))
                self.db.execute("UPDATE meta SET value=? WHERE key='handeye' AND value IS NOT ?", (__version__, __version__))  # no write when it holds this version
        except sqlite3.OperationalError as exc:
            if "readonly" not in str(exc):
                raise
            raise DatabaseError(f"{self.path} is read-only: runs cannot be added to it; make it writable or use another folder") from None

    def _check_writable(self) -> None:
        """Refuse a database this process cannot write before SQLite opens it (SQLite would open it for
        reading and fail at the first write)."""
        folder = self.path.parent
        if self.path.is_file() and not os.access(self.path, os.W_OK):
            raise DatabaseError(f"{self.path} is read-only: runs cannot be added to it (`handeye results` still reads it); make it writable or use another folder")
        if folder.is_dir() and not os.access(folder, os.W_OK):
            raise DatabaseError(f"{self.path}: its folder {folder} is read-only, and SQLite writes its journal beside the database; make the folder writable or use another folder")

    def _connect_read_only(self) -> sqlite3.Connection:
        """A connection that reads the file and never writes it. A WAL database in a folder this process cannot
        write has no shared-memory file SQLite can make there; with no write-ahead log beside it, the file holds
        every commit and is read as unchanging (``immutable=1``)."""
        if self.path.is_file() and not os.access(self.path, os.R_OK):
            raise DatabaseError(f"{self.path} cannot be read (permission denied)")
        uri = self.path.resolve().as_uri()
        db = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=30)
        try:
            db.execute("SELECT count(*) FROM sqlite_master").fetchone()
            return db
        except sqlite3.DatabaseError as exc:
            db.close()
            if not isinstance(exc, sqlite3.OperationalError) or os.access(self.path.parent, os.W_OK):
                raise
        wal = self.path.with_name(self.path.name + "-wal")
        if wal.is_file() and wal.stat().st_size > 0:
            raise DatabaseError(f"{self.path} is read-only, in a read-only folder, beside a write-ahead log ({wal.name}) SQLite cannot read there; make the folder writable, or copy the folder elsewhere to read it")
        return sqlite3.connect(f"{uri}?mode=ro&immutable=1", uri=True, timeout=30)

    def _fetch(self, table: str, query: str, params=()) -> list:
        """The rows of a query that reads ``table``. Text that is not UTF-8 passes SQLite's integrity check but
        cannot be read: it is reported as damage, naming its row."""
        try:
            return self.db.execute(query, params).fetchall()
        except sqlite3.OperationalError as exc:
            if "Could not decode to UTF-8" not in str(exc):
                raise
            raise self._not_text(table) from None

    def _not_text(self, table: str) -> DatabaseError:
        """The damage behind a decoding error: the first stored text that is not UTF-8, in ``table`` first, by its row's key."""
        order = [table] + [t for t in _KEYS if t != table]
        columns = {t: [row[1] for row in self.db.execute(f"PRAGMA table_info({t})")] for t in order}
        shown = lambda value: repr(value.decode("utf-8", "backslashreplace")) if isinstance(value, bytes) else str(value)  # noqa: E731
        self.db.text_factory = bytes
        try:
            for name in order:
                keys = _KEYS[name]
                for column in columns[name]:
                    for row in self.db.execute(f"SELECT {', '.join(keys)}, {column} FROM {name} WHERE typeof({column}) = 'text'"):
                        try:
                            row[-1].decode("utf-8")
                        except UnicodeDecodeError:
                            where = ", ".join(f"{'experiment' if key == 'id' else key} {shown(value)}" for key, value in zip(keys, row))
                            return DatabaseError(f"{self.path}: the database is damaged: table {name}, {where}: its {column} is not UTF-8 text; restore it from a copy or start a new folder")
        finally:
            self.db.text_factory = str
        return DatabaseError(f"{self.path}: the database is damaged: a stored text is not UTF-8; restore it from a copy or start a new folder")

    def _migrate_from_3(self) -> None:
        """Schema 3 -> 4 in one transaction: the experiments get a method, the
        semantics they ran under (release 0.1's), their perturbation out of
        the config, and a digest; runs and generations are kept as they are."""
        rows = self._fetch("experiments", "SELECT id, name, scene, kinematics, config, seed, world FROM experiments")
        try:
            with self.db:
                self.db.execute("ALTER TABLE experiments RENAME TO experiments_v3")
                self.db.execute(_EXPERIMENTS)
                for id_, name, scene, kinematics, config, seed, world in rows:
                    settings = json.loads(config)
                    perturbation = settings.pop("perturbation", None)
                    fitness = settings.pop("fitness", "text")
                    least, most = settings.pop("min_size", 40), settings.pop("max_initial_size", 100)
                    sem = dict(PREVIOUS.to_json(), fitness=fitness, initial_sizes=[least, most])
                    digest = settings_digest(scene, kinematics, "gp", settings, sem, perturbation, seed)
                    self.db.execute(
                        "INSERT INTO experiments (id, name, scene, kinematics, method, config, semantics, perturbation, seed, world, digest) VALUES (?, ?, ?, ?, 'gp', ?, ?, ?, ?, ?, ?)",
                        (id_, name, scene, kinematics, json.dumps(settings, sort_keys=True), json.dumps(sem, sort_keys=True), json.dumps(perturbation, sort_keys=True), seed, world, digest),
                    )
                self.db.execute("DROP TABLE experiments_v3")
                self.db.execute("UPDATE meta SET value=? WHERE key='schema'", (str(SCHEMA_VERSION),))
        except sqlite3.DatabaseError as exc:
            raise DatabaseError(f"{self.path}: could not migrate the schema-3 database ({exc}); its runs are untouched; open it with release 0.1 or use another folder") from None

    # -- experiments --------------------------------------------------------
    def experiment(self, name: str, scene: str, kinematics: str, config: dict, seed: int, world: str = "", *, method: str = "gp", semantics: dict | None = None, perturbation: dict | None = None) -> int:
        """The id of the experiment with these settings, made if new. An
        existing one must have been run in the same simulated world: another
        table, image or code version under the same settings is refused,
        naming it."""
        semantics = DEFAULT.to_json() if semantics is None else semantics
        digest = settings_digest(scene, kinematics, method, config, semantics, perturbation, seed)
        rows = self._fetch("experiments", "SELECT id, world FROM experiments WHERE digest=?", (digest,))
        row = rows[0] if rows else None
        if row is not None:
            if row[1] != world:
                raise DatabaseError(
                    f"{self.path}: experiment {row[0]} ({name}, seed {seed}) has the same settings but was run in another simulated world "
                    f"(world {row[1][:12]}, now {world[:12]}: another look-up table, scene image or code version); its runs would mix with these: use another folder"
                )
            return int(row[0])
        with self.db:
            cursor = self.db.execute(
                "INSERT INTO experiments (name, scene, kinematics, method, config, semantics, perturbation, seed, world, digest) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (name, scene, kinematics, method, json.dumps(config, sort_keys=True), json.dumps(semantics, sort_keys=True), json.dumps(perturbation, sort_keys=True), seed, world, digest),
            )
        return int(cursor.lastrowid)

    def experiments(self) -> list[dict]:
        """Every experiment, in id order, with its run and solution counts."""
        rows = self._fetch(
            "experiments",
            "SELECT e.id, e.name, e.scene, e.kinematics, e.method, e.config, e.semantics, e.perturbation, e.seed, e.world, e.digest, "
            "count(r.run), sum(r.solved_generation IS NOT NULL) FROM experiments e LEFT JOIN runs r ON r.experiment = e.id GROUP BY e.id ORDER BY e.id",
        )
        return [self._experiment_row(row) for row in rows]

    def experiment_info(self, experiment: int) -> dict | None:
        rows = self._fetch(
            "experiments",
            "SELECT e.id, e.name, e.scene, e.kinematics, e.method, e.config, e.semantics, e.perturbation, e.seed, e.world, e.digest, "
            "count(r.run), sum(r.solved_generation IS NOT NULL) FROM experiments e LEFT JOIN runs r ON r.experiment = e.id WHERE e.id=? GROUP BY e.id",
            (experiment,),
        )
        return self._experiment_row(rows[0]) if rows else None

    def _experiment_row(self, row) -> dict:
        decoded = {}
        for column, text, kinds in (("config", row[5], (dict,)), ("semantics", row[6], (dict,)), ("perturbation", row[7], (dict, type(None)))):
            try:
                decoded[column] = json.loads(text)
                readable = isinstance(decoded[column], kinds)
            except (TypeError, ValueError):
                readable = False
            if not readable:
                raise DatabaseError(f"{self.path}: experiment {row[0]}: its {column} is not what this version wrote ({str(text)[:60]!r}); the database is damaged")
        return {
            "id": row[0], "name": row[1], "scene": row[2], "kinematics": row[3], "method": row[4], **decoded,
            "seed": row[8], "world": row[9], "digest": row[10], "runs": int(row[11] or 0), "solved": int(row[12] or 0),
        }

    # -- runs ---------------------------------------------------------------
    def finished_runs(self, experiment: int) -> set[int]:
        return {int(r[0]) for r in self._fetch("runs", "SELECT run FROM runs WHERE experiment=?", (experiment,))}

    def add_run(self, experiment: int, run: int, record: dict) -> None:
        """Write one finished run and its generations in one transaction."""
        self.add_runs(experiment, [record | {"run": run}])

    def add_runs(self, experiment: int, records: list[dict]) -> None:
        """Write whole runs (each record carries its ``run``) in one transaction."""
        with self.db:
            self.db.executemany(
                "INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [(experiment, r["run"], json.dumps(r["seed"]), r["solved_generation"], r["best_program"], r["best_cost"], r["first_solution"], r["best_solution"], json.dumps(r["elite_sizes"]), r["seconds"]) for r in records],
            )
            self.db.executemany(
                "INSERT OR REPLACE INTO generations VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [(experiment, r["run"], g["generation"], g["best_cost"], g["mean_cost_top"], g["best_size"], g["mean_size_top"], int(g["solved"]), g["solutions"], g.get("best_program", "")) for r in records for g in r["generations"]],
            )

    def _checked(self, text, experiment: int, run: int, column: str):
        """A stored program read back: it must still parse."""
        if text is None or text == "":
            return text
        try:
            parse(text)
        except ProgramError as exc:
            raise DatabaseError(f"{self.path}: experiment {experiment}, run {run}: the stored {column} is not a program ({exc})") from None
        return text

    def runs(self, experiment: int, generations: bool = True, limit: int | None = None) -> list[dict]:
        """Every finished run of an experiment (the first ``limit`` by index), in
        run order, with its generations; every stored program is checked."""
        query = f"SELECT {_RUN_COLUMNS} FROM runs WHERE experiment=? " + ("AND run < ? " if limit is not None else "") + "ORDER BY run"
        rows = self._fetch("runs", query, (experiment,) if limit is None else (experiment, limit))
        per_run: dict[int, list] = {}
        if generations:
            gquery = "SELECT run, generation, best_cost, mean_cost_top, best_size, mean_size_top, solved, solutions, best_program FROM generations WHERE experiment=? ORDER BY run, generation"
            for g in self._fetch("generations", gquery, (experiment,)):
                per_run.setdefault(g[0], []).append(
                    {"generation": g[1], "best_cost": g[2], "mean_cost_top": g[3], "best_size": g[4], "mean_size_top": g[5], "solved": bool(g[6]), "solutions": g[7], "best_program": g[8]}
                )
        out = []
        for row in rows:
            run = row[0]
            for column, value, fits in (("solved_generation", row[2], row[2] is None or (isinstance(row[2], int) and row[2] >= 0)), ("best_cost", row[4], isinstance(row[4], (int, float)))):
                if not fits:
                    raise DatabaseError(f"{self.path}: experiment {experiment}, run {run}: the stored {column} is not a number this version wrote ({value!r}); the database is damaged")
            try:
                seed, elite_sizes = json.loads(row[1]), json.loads(row[7])
            except (TypeError, ValueError):
                raise DatabaseError(f"{self.path}: experiment {experiment}, run {run}: its seed or elite sizes are not JSON; the database is damaged") from None
            out.append({
                "run": run, "seed": seed, "solved_generation": row[2],
                "best_program": self._checked(row[3], experiment, run, "best_program"), "best_cost": row[4],
                "first_solution": self._checked(row[5], experiment, run, "first_solution"), "best_solution": self._checked(row[6], experiment, run, "best_solution"),
                "elite_sizes": elite_sizes, "seconds": row[8], "generations": per_run.get(run, []),
            })
        return out

    # -- other studies' records --------------------------------------------
    def trial(self, study: str, key: dict) -> dict | None:
        rows = self._fetch("trials", "SELECT record FROM trials WHERE study=? AND key=?", (study, json.dumps(key, sort_keys=True)))
        return json.loads(rows[0][0]) if rows else None

    def add_trial(self, study: str, key: dict, record: dict) -> None:
        with self.db:
            self.db.execute("INSERT OR REPLACE INTO trials VALUES (?, ?, ?)", (study, json.dumps(key, sort_keys=True), json.dumps(record)))

    def trials(self, study: str) -> dict[str, dict]:
        """Every record of a study, by its key (the key's JSON text)."""
        return {key: json.loads(record) for key, record in self._fetch("trials", "SELECT key, record FROM trials WHERE study=?", (study,))}

    def add_trials(self, study: str, items: list[tuple[str, dict]]) -> None:
        """Records (key JSON text, record) of a study in one transaction: a chunk of robot trials is all there or not at all."""
        with self.db:
            self.db.executemany("INSERT OR REPLACE INTO trials VALUES (?, ?, ?)", [(study, key, json.dumps(record)) for key, record in items])

    def stage(self, name: str, settings: dict) -> dict | list | None:
        """A finished stage's stored result (JSON), by its name and a digest of its settings; ``None`` if not there."""
        return self.trial(f"stage:{name}", {"digest": _digest(settings)})

    def add_stage(self, name: str, settings: dict, value) -> None:
        self.add_trial(f"stage:{name}", {"digest": _digest(settings)}, value)

    def close(self) -> None:
        self.db.close()
