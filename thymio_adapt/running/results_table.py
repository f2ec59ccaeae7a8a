"""
One results table per study: a row per finished run, in ``<study dir>/results.sqlite``.

Why SQLite (standard library) rather than Parquet: a row is committed in its own transaction the
moment its run finishes, so the table never holds a half-written row and an interrupted study
keeps every finished run (the resume logic relies on that); several readers may open it while a
study runs; and it needs no extra dependency. pandas reads it in one line::

    pandas.read_sql("SELECT * FROM runs", sqlite3.connect("runs/seed000_learning/results.sqlite"))

Columns: ``run_id`` (primary key), ``study``, ``variant``, ``config_id`` (hash of the configuration
without its seed), ``config_hash``, ``seed``, ``bag``, ``wall_seconds``, ``sim_seconds``, ``host``,
``attempts``, ``finished_at`` (UTC ISO time), ``config_json`` (the resolved configuration), then
one column per measure a run returned (named after it; ``m_<name>`` when the name is taken,
e.g. ``m_variant``): numbers and strings as they are, anything else (lists,
mappings) as JSON text; ``measures_json`` holds all measures exactly (floats round-trip), which is
what :func:`read_measures` gives back to the analysis instead of reopening the bags.

Imports the standard library only.
"""

from __future__ import annotations

import json
import math
import sqlite3
from contextlib import closing, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from thymio_adapt.config import ConfigError

TABLE_FILE = "results.sqlite"
TABLE = "runs"

#: Fixed columns and their SQLite types; measures may not reuse these names.
FIXED_COLUMNS: dict[str, str] = {
    "run_id": "TEXT PRIMARY KEY",
    "study": "TEXT NOT NULL",
    "variant": "TEXT NOT NULL",
    "config_id": "TEXT NOT NULL",
    "config_hash": "TEXT NOT NULL",
    "seed": "INTEGER NOT NULL",
    "bag": "TEXT",
    "wall_seconds": "REAL",
    "sim_seconds": "REAL",
    "host": "TEXT",
    "attempts": "INTEGER",
    "finished_at": "TEXT",
    "config_json": "TEXT",
    "measures_json": "TEXT NOT NULL",
}


@dataclass
class RunRow:
    """What the table stores about one finished run."""

    run_id: str
    study: str
    variant: str
    config_id: str
    config_hash: str
    seed: int
    bag: str | None
    wall_seconds: float
    sim_seconds: float | None
    host: str
    attempts: int = 1
    finished_at: str = ""
    config: dict[str, Any] = field(default_factory=dict)
    measures: dict[str, Any] = field(default_factory=dict)


def table_path(path: str | Path) -> Path:
    """
    Return the table file.

    ``path`` itself when it names a ``.sqlite`` file, else inside the study directory.
    """
    path = Path(path)
    return path if path.suffix in (".sqlite", ".db") else path / TABLE_FILE


def _column_value(value: Any) -> tuple[str, Any]:
    """(SQLite type, stored value) of one measure."""
    if isinstance(value, bool):
        return "INTEGER", int(value)
    if isinstance(value, int):
        return "INTEGER", value
    if isinstance(value, float):
        return "REAL", value if math.isfinite(value) else None
    if isinstance(value, str):
        return "TEXT", value
    if value is None:
        return "", None
    return "TEXT", json.dumps(value, sort_keys=True, allow_nan=True)


def measure_column(name: str) -> str:
    """
    Return the column of a measure.

    Its name, or ``m_<name>`` when that is one of the fixed columns.
    """
    return f"m_{name}" if name in FIXED_COLUMNS or name.startswith("m_") else name


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


@contextmanager
def _readable(path: Path):
    """Turn SQLite's error on a damaged table into a ConfigError saying what to do."""
    try:
        yield
    except sqlite3.DatabaseError as exc:
        raise ConfigError(
            f"{path}: not a readable results table ({exc}); delete it (the bags stay and are "
            "read instead), or run again with --fresh or --force to start the study anew"
        ) from None


class ResultsTable:
    """The table of one study directory (created on first use)."""

    def __init__(self, path: str | Path) -> None:
        self.path = table_path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._db(transaction=True) as db:
            cols = ", ".join(f"{_quote(k)} {t}" for k, t in FIXED_COLUMNS.items())
            db.execute(f"CREATE TABLE IF NOT EXISTS {TABLE} ({cols})")

    def _connect(self) -> sqlite3.Connection:
        return sqlite3.connect(self.path, timeout=30.0)

    @contextmanager
    def _db(self, transaction: bool = False) -> Iterator[sqlite3.Connection]:
        """Open the table (a damaged one said as :func:`_readable` does); commit if transaction."""
        with _readable(self.path), closing(self._connect()) as db:
            if transaction:
                with db:
                    yield db
            else:
                yield db

    def columns(self) -> list[str]:
        with self._db() as db:
            return [r[1] for r in db.execute(f"PRAGMA table_info({TABLE})")]

    def put(self, row: RunRow) -> None:
        """Insert (or replace) the row of one run, in one transaction."""
        values: dict[str, Any] = {
            "run_id": row.run_id,
            "study": row.study,
            "variant": row.variant,
            "config_id": row.config_id,
            "config_hash": row.config_hash,
            "seed": int(row.seed),
            "bag": row.bag,
            "wall_seconds": float(row.wall_seconds),
            "sim_seconds": None if row.sim_seconds is None else float(row.sim_seconds),
            "host": row.host,
            "attempts": int(row.attempts),
            "finished_at": row.finished_at,
            "config_json": json.dumps(row.config, sort_keys=True),
            "measures_json": json.dumps(row.measures, sort_keys=True, allow_nan=True),
        }
        types: dict[str, str] = {}
        for name, value in sorted(row.measures.items()):
            col = measure_column(name)
            types[col], values[col] = _column_value(value)
        with self._db(transaction=True) as db:
            existing = {r[1] for r in db.execute(f"PRAGMA table_info({TABLE})")}
            for name in sorted(types.keys() - existing):
                db.execute(f"ALTER TABLE {TABLE} ADD COLUMN {_quote(name)} {types[name]}")
            names = list(values)
            db.execute(
                f"INSERT OR REPLACE INTO {TABLE} ({', '.join(map(_quote, names))}) "
                f"VALUES ({', '.join('?' * len(names))})",
                [values[n] for n in names],
            )

    def delete(self, run_ids: list[str]) -> None:
        with self._db(transaction=True) as db:
            db.executemany(f"DELETE FROM {TABLE} WHERE run_id = ?", [(i,) for i in run_ids])

    def run_ids(self) -> set[str]:
        with self._db() as db:
            return {r[0] for r in db.execute(f"SELECT run_id FROM {TABLE}")}

    def rows(self) -> list[dict[str, Any]]:
        """Every row as a dict, by run id; ``measures`` and ``config`` decoded from their JSON."""
        return list(iter_rows(self.path))


def iter_rows(path: str | Path) -> Iterator[dict[str, Any]]:
    path = table_path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no results table")
    with _readable(path), closing(
        sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30.0)
    ) as db:
        db.row_factory = sqlite3.Row
        for r in db.execute(f"SELECT * FROM {TABLE} ORDER BY run_id"):
            out = {k: r[k] for k in FIXED_COLUMNS if k not in ("measures_json", "config_json")}
            out["config"] = json.loads(r["config_json"]) if r["config_json"] else {}
            out["measures"] = json.loads(r["measures_json"])
            yield out


def read_measures(path: str | Path) -> dict[str, dict[str, Any]]:
    """
    Return ``{run_id: measures}`` of every finished run in a study's table.

    ``{run_id: measures}`` of every finished run in a study's table (``path``: the study directory
    or the table file): what the analysis needs, without reopening any bag.
    """
    return {row["run_id"]: row["measures"] for row in iter_rows(path)}


__all__ = [
    "FIXED_COLUMNS",
    "ResultsTable",
    "RunRow",
    "TABLE",
    "TABLE_FILE",
    "iter_rows",
    "measure_column",
    "read_measures",
    "table_path",
]
