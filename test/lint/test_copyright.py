"""
ament_copyright: the license is declared once, for the whole package, and consistently.

ament_python's template skips ament_copyright until the sources carry headers; this package
declares its license in package.xml and setup.py (MIT) and carries no per-file headers, so the
per-file check runs only where ament_copyright is installed *and* asked for
(THYMIO_ADAPT_COPYRIGHT_HEADERS=1). The declarations are checked always.
"""

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.copyright
@pytest.mark.linter
def test_license_declared_consistently():
    package = (ROOT / "package.xml").read_text()
    setup = (ROOT / "setup.py").read_text()
    assert re.findall(r"<license>([^<]+)</license>", package) == ["MIT"]
    assert 'license="MIT"' in setup


@pytest.mark.copyright
@pytest.mark.linter
@pytest.mark.skipif(
    os.environ.get("THYMIO_ADAPT_COPYRIGHT_HEADERS") != "1",
    reason="no per-file copyright headers (the license is declared in package.xml)",
)
def test_copyright():
    main = pytest.importorskip("ament_copyright.main").main
    rc = main(argv=[str(ROOT / "thymio_adapt"), str(ROOT / "test")])
    assert rc == 0, "Found errors"
