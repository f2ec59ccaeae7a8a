"""
ament_flake8 (the ROS 2 linter test of ament_python packages) on the package.

99 columns, ament's ignore list. Uses ament_flake8 when importable, else plain flake8 with the same
configuration (test/lint/flake8.ini).
"""

import os
import subprocess
import sys

import pytest
from lint.scope import HERE, ROOT, checked

CONFIG = HERE / "flake8.ini"


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    files = checked("flake8")
    assert len(files) > 10
    try:
        from ament_flake8.main import main_with_errors
    except ImportError:
        main_with_errors = None
    if main_with_errors is not None:
        cwd = os.getcwd()
        os.chdir(ROOT)
        try:
            rc, errors = main_with_errors(argv=["--config", str(CONFIG), *files])
        finally:
            os.chdir(cwd)
        assert rc == 0, f"Found {len(errors)} code style errors / warnings:\n" + "\n".join(errors)
    else:
        res = subprocess.run(
            [sys.executable, "-m", "flake8", "--config", str(CONFIG), *files],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        assert res.returncode == 0, res.stdout[-5000:]
