"""
The manifest of a study directory.

Which study and configurations made it, and where each run stands.

``<study dir>/manifest.json`` names the study, holds a hash over every run's resolved configuration
and lists the runs (id, variant, seed, configuration hash, bag path, status). Running the same
study again into the same directory resumes it: a run counts as finished only when its results row
exists *and* its outputs are complete on disk (:func:`bag_finished`: the MCAP file was closed, i.e.
ends with a footer pointing at a summary section and the MCAP magic, and holds the expected number
of records). Unfinished runs lose their partial outputs and run again. A directory made by another
study or another configuration is refused with :class:`StudyDirError` (a ConfigError: exit 2).

Imports the standard library, PyYAML (metadata.yaml) and, from the package, only
:class:`~thymio_adapt.config.ConfigError`.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import os
import shutil
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

MANIFEST = "manifest.json"
STAGING = ".staging"
SCHEMA_VERSION = 1
MCAP_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_OPCODE = 0x02
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4  # opcode, record length, summary_start, summary_offset_start, crc

PENDING, DONE = "pending", "done"


def _config_error_base() -> type[Exception]:
    try:  # the package's user-error type, so the CLI exits with 2 and no traceback
        from thymio_adapt.config import ConfigError
    except Exception:  # pragma: no cover - the package is always there in practice
        return ValueError
    return ConfigError


class StudyDirError(_config_error_base()):
    """
    The study directory belongs to another study or configuration.

    Or its manifest is unreadable.
    """


def canonical_json(data: Any) -> str:
    """JSON with sorted keys and no whitespace: equal data gives equal text (and equal hashes)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True, default=str)


def config_hash(config: dict[str, Any], *, without: Iterable[str] = ()) -> str:
    """sha256 (hex, first 16 digits) of a resolved configuration, ``without`` top-level keys."""
    skip = set(without)
    data = {k: v for k, v in config.items() if k not in skip}
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class StudyRun:
    """
    One unit of work (one repetition of one configuration), as plain picklable data.

    ``bag`` is relative to the study directory (or None for a run without a bag);
    ``expected_records`` maps topic patterns (fnmatch, e.g. ``/*/fitness``) to the number of
    messages a finished bag holds on all matching topics together.
    """

    run_id: str
    variant: str
    seed: int
    config: dict[str, Any]
    bag: str | None = None
    expected_records: dict[str, int] = field(default_factory=dict)

    @property
    def config_hash(self) -> str:
        return config_hash(self.config)

    @property
    def config_id(self) -> str:
        """Return the configuration without its seed: every repetition of a variant shares it."""
        return config_hash(self.config, without=("seed",))


# -- outputs -------------------------------------------------------------------------------------
def _mcap_closed(path: Path) -> tuple[bool, str]:
    try:
        size = path.stat().st_size
        if size < _FOOTER_LEN + 2 * len(MCAP_MAGIC):
            return False, f"{path.name}: too short for a closed MCAP file"
        with path.open("rb") as f:
            f.seek(size - _FOOTER_LEN - len(MCAP_MAGIC))
            tail = f.read()
    except OSError as exc:
        return False, f"{path.name}: {exc}"
    if not tail.endswith(MCAP_MAGIC):
        return False, f"{path.name}: no MCAP end magic (not closed)"
    if tail[0] != _FOOTER_OPCODE:
        return False, f"{path.name}: no MCAP footer record"
    summary_start = struct.unpack_from("<Q", tail, 9)[0]
    if summary_start == 0:
        return False, f"{path.name}: MCAP file without summary section"
    return True, ""


def bag_finished(bag: Path, expected_records: dict[str, int] | None = None) -> tuple[bool, str]:
    """
    Tell whether ``bag`` was closed and holds the expected record counts.

    (True, '') when ``bag`` (a rosbag2 directory or ``.mcap`` file) was closed and holds the
    expected record counts, else (False, why). Reads only metadata.yaml and the MCAP footers.
    """
    from thymio_adapt.config.safe_yaml import load_file

    bag = Path(bag)
    if bag.is_file():
        files, counts = [bag], None
    elif (bag / "metadata.yaml").is_file():
        try:
            info = load_file(bag / "metadata.yaml")[
                "rosbag2_bagfile_information"
            ]
            files = [bag / p for p in info["relative_file_paths"]]
            counts = {
                t["topic_metadata"]["name"]: int(t["message_count"])
                for t in info.get("topics_with_message_count") or []
            }
        except Exception as exc:  # any malformed metadata means: not finished
            return False, f"{bag}: unreadable metadata.yaml ({type(exc).__name__}: {exc})"
    else:
        return False, f"{bag}: missing (or without metadata.yaml)"
    if not files:
        return False, f"{bag}: metadata lists no storage file"
    for f in files:
        ok, why = _mcap_closed(f)
        if not ok:
            return False, f"{bag}: {why}"
    for pattern, want in (expected_records or {}).items():
        if counts is None:
            return False, f"{bag}: a bare .mcap file has no record counts to check"
        have = sum(n for topic, n in counts.items() if fnmatch.fnmatchcase(topic, pattern))
        if have != want:
            return False, f"{bag}: {have} records on {pattern}, expected {want}"
    return True, ""


def remove_path(path: Path) -> None:
    """Delete a file or directory tree if it exists."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def run_finished(study_dir: Path, run: StudyRun) -> tuple[bool, str]:
    """Whether the outputs of ``run`` are complete (a run without a bag has none to check)."""
    if run.bag is None:
        return True, ""
    return bag_finished(Path(study_dir) / run.bag, run.expected_records)


# -- the manifest --------------------------------------------------------------------------------
def study_hash(runs: list[StudyRun]) -> str:
    """One hash over every run's id, bag path and resolved configuration (order-independent)."""
    items = sorted((r.run_id, r.bag or "", r.config_hash) for r in runs)
    return hashlib.sha256(canonical_json(items).encode()).hexdigest()[:16]


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@dataclass
class Manifest:
    """The study directory's manifest; :meth:`prepare` creates or checks it."""

    study_dir: Path
    study: str
    hash: str  # noqa: A003 (the manifest's field name)
    runs: dict[str, dict[str, Any]]

    @property
    def path(self) -> Path:
        return self.study_dir / MANIFEST

    @staticmethod
    def read(study_dir: str | Path) -> "Manifest | None":
        path = Path(study_dir) / MANIFEST
        if not path.is_file():
            return None
        try:
            data = json.loads(path.read_text())
            return Manifest(
                Path(study_dir),
                str(data["study"]),
                str(data["study_hash"]),
                {r["run_id"]: r for r in data["runs"]},
            )
        except Exception as exc:
            raise StudyDirError(
                f"{path}: unreadable study manifest ({type(exc).__name__}: {exc}); "
                "delete the directory or choose another output directory"
            ) from None

    @classmethod
    def prepare(cls, study_dir: str | Path, study: str, runs: list[StudyRun]) -> "Manifest":
        """
        Return the manifest of ``study_dir`` for ``runs``.

        Created when there is none, returned when it matches, :class:`StudyDirError` when it was
        made by another study or configuration.
        """
        study_dir = Path(study_dir)
        ids = [r.run_id for r in runs]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"run ids must be unique; repeated: {dup[:5]}")
        want = study_hash(runs)
        old = cls.read(study_dir)
        if old is not None:
            if old.study != study or old.hash != want:
                raise StudyDirError(_mismatch_message(old, study, runs))
            return old
        study_dir.mkdir(parents=True, exist_ok=True)
        entries = {
            r.run_id: {
                "run_id": r.run_id,
                "variant": r.variant,
                "seed": r.seed,
                "config_hash": r.config_hash,
                "config_id": r.config_id,
                "bag": r.bag,
                "status": PENDING,
            }
            for r in runs
        }
        manifest = cls(study_dir, study, want, entries)
        manifest.save()
        return manifest

    def save(self) -> None:
        data = {
            "schema_version": SCHEMA_VERSION,
            "study": self.study,
            "study_hash": self.hash,
            "runs": [self.runs[k] for k in sorted(self.runs)],
        }
        _atomic_write(self.path, json.dumps(data, indent=1, sort_keys=True) + "\n")

    def set_status(self, run_id: str, status: str, save: bool = True, **info: Any) -> None:
        entry = self.runs[run_id]
        entry["status"] = status
        entry.update(info)
        if save:
            self.save()

    def status(self, run_id: str) -> str:
        return self.runs[run_id]["status"]


def _mismatch_message(old: Manifest, study: str, runs: list[StudyRun]) -> str:
    where = old.path.parent
    if old.study != study:
        return (
            f"{where} holds study {old.study!r}, not {study!r}: choose another output directory "
            "(--out) or delete that one"
        )
    have = {k: v.get("config_hash") for k, v in old.runs.items()}
    want = {r.run_id: r.config_hash for r in runs}
    changed = sorted(k for k in want.keys() & have.keys() if want[k] != have[k])
    added = sorted(want.keys() - have.keys())
    removed = sorted(have.keys() - want.keys())
    parts = []
    for label, items in (("changed configuration", changed), ("new", added), ("missing", removed)):
        if items:
            more = f" and {len(items) - 3} more" if len(items) > 3 else ""
            parts.append(f"{label}: {', '.join(items[:3])}{more}")
    return (
        f"{where} was made by study {study!r} with a different configuration ("
        + "; ".join(parts or ["bag paths differ"])
        + "): choose another output directory (--out), "
        "or delete it to start afresh"
    )


def clear_staging(study_dir: Path) -> None:
    """
    Remove partial outputs of interrupted attempts.

    Runs write into ``.staging`` and move when done.
    """
    remove_path(Path(study_dir) / STAGING)


def check_study_dir(out: Path, study: str, runs: list, force: bool = False) -> None:
    """
    Check the study directory ``out`` against its manifest (``--force``: delete it first).

    An existing output folder is resumed when this study with this configuration made it (its
    manifest says so), refused when another study or configuration made it or it holds anything
    else, and deleted first with ``--force``.
    """
    from thymio_adapt.config import ConfigError

    if not out.exists() or (out.is_dir() and not any(out.iterdir())):
        return
    if force:
        resolved = out.resolve()
        if resolved in (Path("/"), Path.home().resolve()) or Path.cwd().resolve().is_relative_to(
            resolved
        ):
            raise ConfigError(
                f"--force: refusing to delete {out} (the root, home or current directory)"
            )
        remove_path(out)
        return
    if not (out / MANIFEST).is_file():
        raise ConfigError(
            f"{out} exists and was not made by a study run: choose another --out, or --force "
            "to delete it first"
        )
    old = Manifest.read(out)  # unreadable -> StudyDirError (exit 2)
    if old.study != study or old.hash != study_hash(runs):
        try:
            Manifest.prepare(out, study, runs)  # raises, naming what differs (writes nothing here)
        except StudyDirError as exc:
            raise StudyDirError(f"{exc}; --force deletes it first") from None


__all__ = [
    "DONE",
    "MANIFEST",
    "Manifest",
    "PENDING",
    "StudyDirError",
    "StudyRun",
    "bag_finished",
    "canonical_json",
    "check_study_dir",
    "clear_staging",
    "config_hash",
    "remove_path",
    "run_finished",
    "study_hash",
]
