"""thymio_adapt: on-line evolution, individual and social learning for Thymio II swarms."""


def _version() -> str:
    """Return the installed version (package.xml's, which setup.py reads), else the source's."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("thymio_adapt")
    except PackageNotFoundError:  # a source tree on sys.path, not installed
        import re
        from pathlib import Path

        xml = Path(__file__).resolve().parents[1] / "package.xml"
        text = xml.read_text() if xml.is_file() else ""
        found = re.search(r"<version>([^<]+)</version>", text)
        return found.group(1) if found else "unknown"


__version__ = _version()
