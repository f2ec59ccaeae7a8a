"""
ament_flake8 (the ROS 2 linter test of ament_python packages) on the package.

99 columns, ament's ignore list, and the flake8 plug-ins a Jazzy machine's ament_flake8 runs with
(its exec_depends: builtins, comprehensions, quotes, docstrings, import-order, class-newline,
blind-except, deprecated; the ``test`` extra installs them). Uses ament_flake8 when importable,
else plain flake8 with the same configuration (test/lint/flake8.ini).
"""

import os
import subprocess
import sys

import pytest
from lint.scope import HERE, ROOT, checked

CONFIG = HERE / "flake8.ini"


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8_runs_with_the_plug_ins_of_a_jazzy_machine():
    import re

    from ament_index_python.packages import get_package_share_directory

    # ament_flake8's own package.xml names them (python3-flake8-<name> exec_depends)
    try:
        xml = open(get_package_share_directory("ament_flake8") + "/package.xml").read()
    except Exception:  # no ament index: the venv's ament_flake8 wheel puts it under sys.prefix
        xml = open(os.path.join(sys.prefix, "share", "ament_flake8", "package.xml")).read()
    plugins = re.findall(r"<exec_depend>python3-(flake8-[a-z-]+)</exec_depend>", xml)
    assert len(plugins) >= 5, xml
    out = subprocess.run(
        [sys.executable, "-m", "flake8", "--version"], capture_output=True, text=True
    ).stdout
    names = "".join(out.split()).lower().replace("_", "-")  # --version wraps its lines
    missing = [p for p in plugins if p not in names]
    assert not missing, f"flake8 runs without {missing}: {out}"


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
