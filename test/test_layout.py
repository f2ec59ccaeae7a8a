"""The layout's rooms keep their import rules, and every module says what it holds."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "thymio_adapt"

#: room -> packages of thymio_adapt it must never import
FORBIDDEN = {
    "adapt": ("ros", "world", "running", "bags", "analysis", "hardware"),
    "bags": ("ros", "adapt", "running", "world"),
    "world": ("ros", "adapt", "running", "bags"),
    "robots": ("ros", "adapt", "running", "bags", "world", "config", "tasks", "controllers"),
    "tasks": ("ros", "adapt", "running", "bags", "world"),
    "controllers": ("ros", "running", "bags", "world"),
    "running": ("ros",),
    "config": ("ros", "adapt", "running", "bags"),
    "hardware": ("ros", "adapt", "running", "bags", "world", "config"),
}
MINE = [
    "adapt/__init__.py",
    "adapt/agent.py",
    "adapt/engine.py",
    "adapt/genome.py",
    "adapt/memome.py",
    "adapt/social.py",
    "adapt/inheritance.py",
    "adapt/learners",
    "bags/__init__.py",
    "bags/bagio.py",
    "bags/convert.py",
    "robots/thymio.py",
    "robots/model.py",
    "robots/__init__.py",
    "tasks/__init__.py",
    "tasks/obstacle_avoidance.py",
    "tasks/forward_speed.py",
    "controllers/__init__.py",
    "controllers/perceptron.py",
    "running/runner.py",
    "running/evaluation.py",
    "running/agents.py",
    "running/seeding.py",
    "running/study.py",
    "config/__init__.py",
    "config/base.py",
    "config/registry.py",
    "hardware/__init__.py",
    "hardware/thymio_link.py",
    "hardware/fake_thymio.py",
    "world/__init__.py",
    "world/sections.py",
    "world/pybullet_world.py",
    "world/base.py",
    "world/ir_model.py",
    "names.py",
    "records.py",
]


def modules():
    for entry in MINE:
        path = PKG / entry
        yield from (sorted(path.rglob("*.py")) if path.is_dir() else [path])


def imported(path: Path):
    """Absolute thymio_adapt sub-packages a module imports (relative imports resolved)."""
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
        base = parts
    else:
        base = parts[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                mod = base[: len(base) - node.level + 1] + (
                    node.module.split(".") if node.module else []
                )
            else:
                mod = (node.module or "").split(".")
            if mod[:1] == ["thymio_adapt"] and len(mod) > 1:
                yield mod[1]
        elif isinstance(node, ast.Import):
            for a in node.names:
                mod = a.name.split(".")
                if mod[0] == "thymio_adapt" and len(mod) > 1:
                    yield mod[1]


@pytest.mark.parametrize("path", list(modules()), ids=lambda p: str(p.relative_to(PKG)))
def test_module_keeps_its_room_rules_and_has_a_docstring(path):
    tree = ast.parse(path.read_text())
    assert ast.get_docstring(tree), f"{path} has no module docstring"
    room = path.relative_to(PKG).parts[0].removesuffix(".py")
    bad = set(imported(path)) & set(FORBIDDEN.get(room, ()))
    assert not bad, f"{path.relative_to(PKG)} imports {sorted(bad)}"


def _all_modules():
    return sorted(PKG.rglob("*.py"))


#: the command line and the study registry sit above the studies and dispatch to them
ABOVE_STUDIES = {"cli.py", "studies/__init__.py"}


def _study_of(path: Path) -> str | None:
    parts = path.relative_to(PKG).parts
    return parts[1] if parts[0] == "studies" and len(parts) > 2 else None


def _study_imports(path: Path) -> set[str]:
    """Studies (``seed000``, ...) a module names, by import or in any string."""
    tree = ast.parse(path.read_text())
    named = set()
    for node in ast.walk(tree):
        text = None
        if isinstance(node, ast.ImportFrom) and node.module:
            text = "." * node.level + node.module
            if node.level:  # relative: resolve against the module's package
                base = list(path.relative_to(PKG.parent).with_suffix("").parts[:-1])
                base = base[: len(base) - node.level + 1]
                text = ".".join(base + node.module.split("."))
            names = [f"{text}.{a.name}" for a in node.names]
            candidates = [text, *names]
        elif isinstance(node, ast.Import):
            candidates = [a.name for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            candidates = [node.value]
        else:
            continue
        for c in candidates:
            for sep in (".", "/"):
                key = f"thymio_adapt{sep}studies{sep}"
                at = c.find(key)
                if at >= 0:
                    rest = c[at + len(key):]
                    named.add(rest.split(sep)[0].split(":")[0] or "studies")
                elif c in (f"thymio_adapt{sep}studies", "thymio_adapt.studies"):
                    named.add("studies")
    return {n for n in named if n and not n.startswith("__")}


@pytest.mark.parametrize("path", _all_modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_the_core_names_no_study_and_no_study_names_another(path):
    rel = str(path.relative_to(PKG))
    if rel in ABOVE_STUDIES:
        return
    named = _study_imports(path) - {"protocol"}
    own = _study_of(path)
    if own is None and not rel.startswith("studies/"):
        assert not named, f"{rel} (core) names the studies {sorted(named)}"
    else:
        others = named - {own, "studies"} if own else named - {"studies"}
        assert not others, f"{rel} names the studies {sorted(others)}"
        assert "studies" not in named or own is None, f"{rel} uses the study registry"
