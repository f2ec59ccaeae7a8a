"""
Where the files shipped with the package live: configs, launch files, the URDF, layouts.

The same names work in the three ways the package is installed:

- the source tree (a git checkout, ``pip install -e``): ``<repo>/config``, ``<repo>/urdf``, ...;
- a colcon install: the package's ament share directory, found with ``ament_index_python``
  (``install/thymio_adapt/share/thymio_adapt``) once ``install/setup.bash`` is sourced, and
  from the installed module's own location when it is not;
- a plain ``pip install``: ``<sys.prefix>/share/thymio_adapt`` (setup.py's ``data_files``).

May import the standard library only (``ament_index_python`` lazily, when installed).
"""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = "thymio_adapt"
#: folders of the share directory (setup.py installs each of them)
SHARED = ("config", "launch", "urdf", "rviz", "foxglove")


def _ament_share() -> Path | None:
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE))
    except (
        PackageNotFoundError,
        ValueError,
        LookupError,
        OSError,
    ):  # OSError: no AMENT_PREFIX_PATH
        return None


def share_dirs() -> list[Path]:
    """Candidate roots holding ``config/``, ``urdf/``, ...: source tree first, then installs."""
    here = Path(__file__).resolve().parent  # .../thymio_adapt
    out = [here.parent]  # the source tree (package.xml beside it)
    ament = _ament_share()
    if ament is not None:
        out.append(ament)
    # <prefix>/lib/pythonX.Y/site-packages/thymio_adapt -> <prefix>/share/thymio_adapt
    if len(here.parents) >= 4:
        out.append(here.parents[3] / "share" / PACKAGE)
    out.append(Path(sys.prefix) / "share" / PACKAGE)
    seen: list[Path] = []
    for p in out:
        if p not in seen:
            seen.append(p)
    return seen


def shared_dirs(kind: str) -> list[Path]:
    """Existing ``<root>/<kind>`` folders, in :func:`share_dirs` order."""
    out = []
    for root in share_dirs():
        if root == Path(__file__).resolve().parent.parent and not (root / "package.xml").is_file():
            continue  # a site-packages folder, not a source tree
        if (root / kind).is_dir():
            out.append(root / kind)
    return out


def shared_file(kind: str, name: str) -> Path:
    """
    Return the first ``<root>/<kind>/<name>`` that exists.

    FileNotFoundError naming where it looked.
    """
    tried = []
    for d in shared_dirs(kind) or [r / kind for r in share_dirs()]:
        p = d / name
        if p.is_file():
            return p
        tried.append(str(p))
    raise FileNotFoundError(f"{kind}/{name} is not installed; looked in: {', '.join(tried)}")


def source_root() -> Path | None:
    """
    Return the source tree when running from one.

    A checkout has package.xml beside the package.
    """
    root = Path(__file__).resolve().parent.parent
    return root if (root / "package.xml").is_file() else None
