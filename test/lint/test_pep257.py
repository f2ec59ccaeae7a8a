"""
ament_pep257 (the ROS 2 docstring linter test) with ament's convention.

Plain pydocstyle with the same ignore list when ament_pep257 is not importable.
"""

import os
import subprocess
import sys

import pytest
from lint.scope import ROOT, checked

#: ament_pep257's "ament" convention (ament_pep257/main.py: _ament_ignore)
AMENT_IGNORE = "D100,D101,D102,D103,D104,D105,D106,D107,D203,D212,D404"


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    files = checked("pep257")
    assert len(files) > 10
    try:
        from ament_pep257.main import main
    except ImportError:
        main = None
    if main is not None:
        cwd = os.getcwd()
        os.chdir(ROOT)
        try:
            rc = main(argv=files)
        finally:
            os.chdir(cwd)
        assert rc == 0, "Found code style errors / warnings"
    else:
        res = subprocess.run(
            [sys.executable, "-m", "pydocstyle", f"--ignore={AMENT_IGNORE}", *files],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        assert res.returncode == 0, res.stdout[-5000:]
