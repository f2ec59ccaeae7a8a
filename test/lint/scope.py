"""
Which files the ament linter tests check.

Every Python file of the package, the launch file, setup.py, the tests and the examples, except
those not yet reformatted to 99 columns / PEP 257 (listed in ``pending_flake8.txt`` /
``pending_pep257.txt``; shrink those lists, never grow them: a new file must pass).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def python_files() -> list[str]:
    files = [
        ROOT / "setup.py",
        *sorted((ROOT / "launch").glob("*.py")),
        *sorted((ROOT / "thymio_adapt").rglob("*.py")),
        *sorted((ROOT / "test").rglob("*.py")),
        *sorted((ROOT / "examples").rglob("*.py")),
    ]
    return [str(f.relative_to(ROOT)) for f in files if "__pycache__" not in f.parts]


def pending(kind: str) -> set[str]:
    path = HERE / f"pending_{kind}.txt"
    return (
        {
            line.strip()
            for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#")
        }
        if path.is_file()
        else set()
    )


def checked(kind: str) -> list[str]:
    skip = pending(kind)
    return [f for f in python_files() if f not in skip]
