"""The layout's rooms keep their import rules, and every module says what it holds."""

import ast
import re
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[2] / "thymio_adapt"

#: modules every room of the core may import: the package root (its version), the records and
#: names robots exchange, provenance, the numba cache and the share folder
BASE = ("__init__", "names", "records", "provenance", "numba_cache", "share", "robots")

#: room -> rooms of thymio_adapt it may import (docs/architecture.md, "may import"); a room is a
#: sub-package or a top-level module; every file of the package belongs to one of these rooms
MAY_IMPORT = {
    "__init__": (),
    "robots": (),
    "names": (),
    "records": ("robots", "names"),
    "provenance": ("__init__",),
    "numba_cache": (),
    "share": (),
    "config": BASE,
    "adapt": BASE + ("config",),
    "bags": BASE + ("config",),
    "hardware": BASE,
    "controllers": BASE + ("config", "adapt"),
    "world": BASE + ("config", "controllers"),
    "tasks": BASE + ("config", "controllers", "world"),
    "analysis": BASE + ("config", "bags"),
    "running": BASE + ("config", "adapt", "bags", "controllers", "world", "tasks", "analysis",
                       "hardware"),
    "ros": BASE + ("config", "adapt", "bags", "controllers", "world", "tasks", "analysis",
                   "hardware", "running"),
    "studies": BASE + ("config", "adapt", "bags", "controllers", "world", "tasks", "analysis",
                       "hardware", "running", "ros"),
    "cli_checks": (),
    "cli": tuple(sorted({"config", "adapt", "bags", "controllers", "world", "tasks", "analysis",
                         "hardware", "running", "ros", "studies", "cli_checks", *BASE})),
}
ROOMS = set(MAY_IMPORT)
#: room -> rooms of thymio_adapt it must never import (the complement of MAY_IMPORT)
FORBIDDEN = {room: tuple(sorted(ROOMS - set(may) - {room})) for room, may in MAY_IMPORT.items()}

#: the one place a room names higher rooms' modules: the configuration's list of shipped plug-in
#: modules, imported by name once the configuration's own names exist (config/registry.py)
PLUGIN_LIST = ("config/registry.py", "BUILTIN_PLUGINS")
#: rooms whose modules may be listed there: the plug-in points' parts
PLUGIN_ROOMS = ("world", "tasks", "controllers", "adapt")

#: a string that is a whole module path of a room (``importlib.import_module`` / ``-m``
#: arguments, entry points); docstrings and messages that mention a module do not match, nor do
#: keys such as ``"thymio_adapt.param_changes"`` (no room of that name)
MODULE_STRING = re.compile(r"thymio_adapt(\.[A-Za-z_]\w*)+(:[A-Za-z_][\w.]*)?")


def room_of(rel: str) -> str:
    """Room of the module at ``rel`` (a path below thymio_adapt/)."""
    return Path(rel).parts[0].removesuffix(".py")


def modules():
    """Every module of the package, found by walking the tree (no list of files)."""
    return sorted(PKG.rglob("*.py"))


def _plugin_list_strings(tree: ast.AST) -> set[int]:
    """Ids of the string nodes of the plug-in list's assignment."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id == PLUGIN_LIST[1] for t in targets):
                return {id(n) for n in ast.walk(node.value) if isinstance(n, ast.Constant)}
    return set()


def imported(rel: str, source: str):
    """
    Yield ``(room, line, how)`` for every package room the module at ``rel`` imports.

    Every node counts: imports at the top, in functions and under ``if``; relative imports are
    resolved; a string holding a whole module path of the package counts as an import of it
    (modules imported by name), except the plug-in list's entries (:func:`test_plugin_list`).
    """
    package = ["thymio_adapt", *Path(rel).parts[:-1]]  # the package a relative import starts at
    tree = ast.parse(source)
    skip = _plugin_list_strings(tree) if rel == PLUGIN_LIST[0] else set()
    for node in ast.walk(tree):
        found = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                keep = len(package) - node.level + 1
                assert keep >= 1, f"{rel}:{node.lineno}: relative import above the package"
                mod = package[:keep] + (node.module.split(".") if node.module else [])
            else:
                mod = (node.module or "").split(".")
            if mod[:1] == ["thymio_adapt"]:
                if len(mod) > 1:
                    found.append(mod[1])
                else:  # from thymio_adapt import <room> / <name of the root>
                    found += [a.name if a.name in ROOMS else "__init__" for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                mod = a.name.split(".")
                if mod[0] == "thymio_adapt":
                    found.append(mod[1] if len(mod) > 1 else "__init__")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            room = node.value.split(":")[0].split(".")[1:2]
            if id(node) not in skip and MODULE_STRING.fullmatch(node.value) and room[0] in ROOMS:
                found += room
        for room in found:
            yield room, getattr(node, "lineno", 0), ast.unparse(node)[:80]


def room_breaks(rel: str, source: str) -> list[str]:
    """Return the imports of the module at ``rel`` (source ``source``) its room forbids."""
    room = room_of(rel)
    assert room in ROOMS, f"{rel}: room {room!r} has no import rules (add it to MAY_IMPORT)"
    may = set(MAY_IMPORT[room]) | {room}
    return [f"{rel}:{line} imports {target}: {how}"
            for target, line, how in imported(rel, source) if target not in may]


@pytest.mark.parametrize("path", modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_module_keeps_its_room_rules_and_has_a_docstring(path):
    source = path.read_text()
    assert ast.get_docstring(ast.parse(source)), f"{path} has no module docstring"
    bad = room_breaks(str(path.relative_to(PKG)), source)
    assert not bad, "\n".join(bad)


def test_the_rules_cover_every_room_and_forbid_every_cycle():
    found = {room_of(str(p.relative_to(PKG))) for p in modules()}
    assert found <= ROOMS, f"rooms without import rules: {sorted(found - ROOMS)}"
    for room, may in MAY_IMPORT.items():
        assert set(may) <= ROOMS, f"{room} may import unknown rooms {sorted(set(may) - ROOMS)}"
    order, left = [], dict(MAY_IMPORT)  # peel off rooms whose allowed imports are all placed
    while left:
        ready = [r for r, may in left.items() if set(may) - {r} <= set(order)]
        assert ready, f"the rules allow a cycle among {sorted(left)}"
        order += ready
        for r in ready:
            del left[r]


def plugin_list_breaks(source: str) -> list[str]:
    """Return the plug-in list's entries that are not plug-in modules registering a part."""
    tree = ast.parse(source)
    ids = _plugin_list_strings(tree)
    listed = [n.value for n in ast.walk(tree) if id(n) in ids]
    if not listed:
        return [f"{PLUGIN_LIST[1]} not found in {PLUGIN_LIST[0]}"]
    bad = []
    for name in listed:
        parts = name.split(".")
        file = PKG.joinpath(*parts[1:]).with_suffix(".py")
        if parts[0] != "thymio_adapt" or len(parts) < 3 or parts[1] not in PLUGIN_ROOMS:
            bad.append(f"{name}: not a module of {', '.join(PLUGIN_ROOMS)}")
        elif not file.is_file():
            bad.append(f"{name}: no such module")
        elif "register(" not in file.read_text():
            bad.append(f"{name}: registers no plug-in")
    return bad


def test_the_plugin_list_names_only_plugins():
    bad = plugin_list_breaks((PKG / PLUGIN_LIST[0]).read_text())
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("entry", ["thymio_adapt.ros.launcher", "thymio_adapt.running.runner",
                                   "thymio_adapt.studies.seed001.plugin", "thymio_adapt.tasks",
                                   "thymio_adapt.world.planar.nothing_here"])
def test_the_checker_catches_a_planted_plugin(entry):
    source = (PKG / PLUGIN_LIST[0]).read_text()
    head = f"{PLUGIN_LIST[1]} = ("
    planted = source.replace(head, f"{head}\n    {entry!r},", 1)
    assert planted != source
    assert plugin_list_breaks(planted), f"{entry} in the plug-in list was not caught"


PLANTED = {
    # room rule broken by a function-local import
    "world/planar/config.py": "def f():\n    from thymio_adapt.tasks.foraging import Foraging\n",
    # ... by a relative import
    "tasks/forward_speed.py": "from ..running import runner\n",
    # ... by a module imported by name
    "running/seeding.py": "import importlib\nimportlib.import_module('thymio_adapt.ros.topics')\n",
    # ... by ``from thymio_adapt import <room>``
    "analysis/stats.py": "if True:\n    from thymio_adapt import running\n",
    # ... by a new file of a room (found by walking the tree)
    "hardware/new_link.py": "import thymio_adapt.config.base\n",
    # ... by a string in the registry outside the plug-in list
    "config/registry.py": "X = 'thymio_adapt.running.runner:run_swarm'\n",
    # ... by a world importing a task
    "world/planar/arenas.py": "from thymio_adapt.tasks import make_task\n",
    # ... by the configuration importing a plug-in room
    "config/base.py": "import thymio_adapt.adapt.neat.params\n",
}


@pytest.mark.parametrize("rel", sorted(PLANTED))
def test_the_checker_catches_a_planted_break(rel):
    path = PKG / rel
    source = path.read_text() if path.is_file() else '"""A module."""\n'
    assert not room_breaks(rel, source), "the unplanted module must pass"
    assert room_breaks(rel, source + PLANTED[rel]), f"a break planted in {rel} was not caught"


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


#: a module longer than this is a grab bag: split it by concern
MAX_LINES = 800


def test_no_source_file_is_over_the_line_limit():
    root = PKG.parent
    files = [*modules(), *(root / "examples").rglob("*.py"), *(root / "tools").rglob("*.py")]
    long = {str(p.relative_to(root)): n for p in files
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert len(files) > 200 and not long, long


#: folders of the test tree that mirror no package folder (linters, the built package, helpers)
TEST_ROOMS = {"lint", "package", "support", "data"}


def test_the_test_tree_mirrors_the_package():
    """A module's tests are found by its path; pytest needs each test file's name to be unique."""
    tests = PKG.parent / "test"
    files = sorted(tests.rglob("test_*.py"))
    names = [p.name for p in files]
    twins = sorted({n for n in names if names.count(n) > 1})
    astray = [str(p.relative_to(tests)) for p in files
              if p.parent != tests and p.relative_to(tests).parts[0] not in TEST_ROOMS
              and not (PKG / p.parent.relative_to(tests)).is_dir()]
    flat = [p.name for p in files if p.parent == tests]
    assert len(files) > 100 and not twins and not astray and not flat, (twins, astray, flat)


#: what in a test's source starts a graph of processes (a swarm over DDS)
GRAPH_STARTS = ("run_graph(", "run_held(", "swarm_held(", 'main(["swarm"', 'cli", "swarm"',
                'start_cli("swarm"', '"launch", "thymio_adapt"', "launch_swarm(")


def _marked_slow(decorators) -> bool:
    return any("slow" in ast.unparse(d) for d in decorators)


def test_every_test_that_starts_a_graph_of_processes_is_marked_slow():
    """The fast set (``-m "not slow"``) runs alone in a few minutes: no swarm of processes."""
    tests = PKG.parent / "test"
    unmarked = []
    for path in sorted(tests.rglob("test_*.py")):
        text = path.read_text()
        tree = ast.parse(text)
        module_slow = any(
            isinstance(n, ast.Assign) and "slow" in ast.unparse(n.value)
            and any(getattr(t, "id", "") == "pytestmark" for t in n.targets)
            for n in tree.body
        )
        if module_slow:
            continue
        for node in tree.body:
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                src = ast.get_source_segment(text, node) or ""
                if any(s in src for s in GRAPH_STARTS) and not _marked_slow(node.decorator_list):
                    unmarked.append(f"{path.relative_to(tests)}::{node.name}")
    assert not unmarked, unmarked
