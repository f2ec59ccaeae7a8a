"""
ruff (ruff.toml: the ament linters' rules) on the tree and mypy (mypy.ini) on the core.

Both run as the venv's executables (the ``test`` extra installs them). Each check also runs on a
planted defect in a scratch file, so a configuration that silences everything fails here too.
mypy reads the core without a cache: about 20 s on two busy cores (not ``slow``: under 30 s).
"""

import subprocess
import sys
from pathlib import Path

import pytest
from lint.scope import ROOT

BIN = Path(sys.executable).parent


def _tool(name: str) -> str:
    path = BIN / name
    assert path.is_file(), f"{path} missing: pip install -e '.[test]' installs {name}"
    return str(path)


def _ruff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [_tool("ruff"), "check", "--no-cache", "--output-format=concise", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )


@pytest.mark.linter
def test_ruff_check_is_clean():
    res = _ruff(".")
    assert res.returncode == 0, res.stdout[-5000:] + res.stderr[-2000:]


@pytest.mark.linter
def test_ruff_finds_a_planted_defect(tmp_path):
    bad = tmp_path / "planted.py"
    bad.write_text(
        '"""Hold defects that ruff.toml selects."""\n\nimport os\n\n\n'
        "def f(x):\n    '''returns x.'''\n    return x" + " " * 90 + "\n"
    )
    res = _ruff("--config", str(ROOT / "ruff.toml"), str(bad))
    assert res.returncode == 1, res.stdout + res.stderr
    # pyflakes, 99 columns, docstring mood and quotes (ament's flake8 and pep257 flag the same)
    for code in ("F401", "E501", "D401", "Q002"):
        assert code in res.stdout, res.stdout


def _mypy(*args: str, cache: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [_tool("mypy"), "--config-file", str(ROOT / "mypy.ini"), "--cache-dir", str(cache),
         *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )


@pytest.mark.linter
def test_mypy_on_the_core_is_clean(tmp_path):
    res = _mypy(cache=tmp_path / "cache")
    assert res.returncode == 0, res.stdout[-5000:] + res.stderr[-2000:]
    assert "Success: no issues found" in res.stdout, res.stdout[-5000:]
    # the baseline's sections all name modules that are there (warn_unused_configs)
    assert "unused section" not in res.stdout + res.stderr, res.stdout + res.stderr


@pytest.mark.linter
def test_mypy_finds_a_planted_defect(tmp_path):
    bad = tmp_path / "planted.py"
    bad.write_text("def half(n: int) -> int:\n    return n / 2\n")
    res = _mypy(str(bad), cache=tmp_path / "cache")
    assert res.returncode == 1, res.stdout + res.stderr
    assert "[return-value]" in res.stdout, res.stdout
