"""The package's layers point one way (docs/design-notes.md, "Layers").

A module may import from its own layer and the layers below it, never from a layer above, and
no two subpackages may import each other, directly or through others. The import graph is read
from the source with :mod:`ast`: every ``import`` and ``from ... import`` of ``sb3_wsis``, at any
depth (inside functions too), so a function-local import cannot hide an edge the way it used to
hide the cycles. A module's layer is that of its first component under ``sb3_wsis``
(``sb3_wsis/envs/joint.py`` is ``envs``); top-level modules go by their name, and the package's
own ``__init__.py`` is ``__init__``.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = "sb3_wsis"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE

#: Low to high; a module may import only from its own layer or a lower one.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "common", "physics", "data"),
    ("system",),
    ("policies",),
    ("controllers",),
    ("envs", "registration"),
    ("evaluation",),
    ("hierarchical",),
    ("training",),
    ("plotting", "reproduce"),
    ("cli", "commands", "rl_zoo", "__init__"),
)
LAYER_OF = {component: level for level, names in enumerate(LAYERS) for component in names}


@dataclass(frozen=True)
class Edge:
    """One import statement: ``source`` (a module) imports ``target`` at ``path:line``."""

    path: str
    line: int
    source: str
    target: str

    @property
    def where(self) -> str:
        return f"{self.path}:{self.line}"


def module_name(path: Path, root: Path) -> str:
    """``sb3_wsis/envs/joint.py`` -> ``sb3_wsis.envs.joint``; a package's ``__init__`` is the package."""
    parts = [root.name, *path.relative_to(root).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def component(module: str) -> str:
    """The first component under the package (``envs`` for ``sb3_wsis.envs.joint``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _is_module(name: str, root: Path) -> bool:
    """Whether ``sb3_wsis.<...>`` names a module or a package of the tree (not an attribute)."""
    rel = Path(*name.split(".")[1:])
    return (root / rel).with_suffix(".py").is_file() or (root / rel / "__init__.py").is_file()


def _targets(node: ast.Import | ast.ImportFrom, source: str, is_package: bool, root: Path) -> list[str]:
    """The package's modules one import statement names."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.level:  # relative: resolved against the importing module's package
        base = source.split(".") if is_package else source.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        module = ".".join([*base, node.module] if node.module else base)
    else:
        module = node.module or ""
    # `from sb3_wsis.x import y` imports the module y when there is one, else an attribute of x.
    names = [f"{module}.{alias.name}" for alias in node.names]
    return [name for name in names if _is_module(name, root)] or [module]


def import_edges(root: Path = ROOT) -> list[Edge]:
    """Every import of the package's own modules, at any depth of every module under ``root``."""
    edges = []
    for path in sorted(root.rglob("*.py")):
        source = module_name(path, root)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if not isinstance(node, ast.Import | ast.ImportFrom):
                continue
            for target in _targets(node, source, path.name == "__init__.py", root):
                if target == root.name or target.startswith(f"{root.name}."):
                    rel = path.relative_to(root.parent).as_posix()
                    edges.append(Edge(rel, node.lineno, source, target))
    return edges


def _layer_name(name: str) -> str:
    level = LAYER_OF[name]
    return f"layer {level} ({', '.join(LAYERS[level])})"


def unplaced(edges: Iterable[Edge], root: Path = ROOT) -> list[str]:
    """Components that have no layer: a new subpackage or top-level module must be given one."""
    modules = {module_name(path, root) for path in root.rglob("*.py")}
    found = {component(m) for m in modules} | {component(e.target) for e in edges}
    return sorted(found - set(LAYER_OF))


def upward(edges: Iterable[Edge]) -> list[str]:
    """Imports from a higher layer, one message each, naming the file and line."""
    out = []
    for e in edges:
        src, dst = component(e.source), component(e.target)
        if src in LAYER_OF and dst in LAYER_OF and LAYER_OF[dst] > LAYER_OF[src]:
            out.append(
                f"{e.where}: {e.source} ({_layer_name(src)}) imports {e.target} from the higher "
                f"{_layer_name(dst)}"
            )
    return out


def cycles(edges: Sequence[Edge]) -> list[str]:
    """Subpackages that import each other, directly or through others: every edge inside each
    such group, naming the file and line."""
    graph: dict[str, set[str]] = {}
    for e in edges:
        src, dst = component(e.source), component(e.target)
        if src != dst:
            graph.setdefault(src, set()).add(dst)

    def reachable(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for nxt in graph.get(todo.pop(), ()):
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return seen

    reach = {node: reachable(node) for node in graph}
    out = []
    for e in edges:
        src, dst = component(e.source), component(e.target)
        if src != dst and src in reach.get(dst, set()):
            out.append(f"{e.where}: {e.source} imports {e.target}, and {dst} leads back to {src}")
    return out


def _report(problems: list[str]) -> str:
    return "\n".join(problems)


def test_every_part_of_the_package_has_a_layer() -> None:
    missing = unplaced(import_edges())
    assert not missing, f"give them a layer in LAYERS and in docs/design-notes.md: {missing}"


def test_no_module_imports_from_a_higher_layer() -> None:
    problems = upward(import_edges())
    assert not problems, _report(problems)


def test_no_two_subpackages_import_each_other() -> None:
    problems = cycles(import_edges())
    assert not problems, _report(problems)


def test_physics_imports_nothing_of_the_package_but_errors() -> None:
    """The physics is pure NumPy over plain numbers, usable and testable on its own."""
    wrong = [
        f"{e.where}: {e.source} imports {e.target}"
        for e in import_edges()
        if component(e.source) == "physics" and component(e.target) not in ("physics", "errors")
    ]
    assert not wrong, _report(wrong)


def test_the_graph_sees_function_local_imports_of_the_real_package() -> None:
    """The check reads the source, not what importing loads: lazy imports are edges too."""
    edges = import_edges()
    assert any(e.source == "sb3_wsis.cli" and e.target == "sb3_wsis.commands.eval" for e in edges)
    assert any(e.source == "sb3_wsis.system.engines" and e.target.endswith("engines.pywake") for e in edges)


@pytest.fixture
def fake_package(tmp_path: Path) -> Path:
    """A tree laid out like the package, with one upward import inside a function and one cycle."""
    root = tmp_path / PACKAGE
    files = {
        "__init__.py": "from sb3_wsis.registration import register_envs\n",
        "registration.py": "",
        "errors.py": "",
        "system/__init__.py": "",
        "system/config.py": "from sb3_wsis.errors import ConfigError\n",
        "controllers/__init__.py": "",
        "controllers/base.py": (
            "from sb3_wsis.system.config import WSISConfig\n\n\n"
            "def team():\n"
            "    from sb3_wsis.envs.joint import WSISJointEnv\n\n"
            "    return WSISJointEnv\n"
        ),
        "envs/__init__.py": "from . import joint\n",
        "envs/joint.py": "from sb3_wsis.controllers import base\n",
        "plotting/__init__.py": "from sb3_wsis.reproduce import report\n",
        "reproduce/__init__.py": "",
        "reproduce/report.py": "from sb3_wsis import plotting\n",
    }
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_the_checks_name_the_file_and_line_of_an_upward_import_and_of_a_cycle(fake_package: Path) -> None:
    edges = import_edges(fake_package)
    assert Edge("sb3_wsis/envs/__init__.py", 1, "sb3_wsis.envs", "sb3_wsis.envs.joint") in edges
    assert upward(edges) == [
        "sb3_wsis/controllers/base.py:5: sb3_wsis.controllers.base (layer 3 (controllers)) imports "
        "sb3_wsis.envs.joint from the higher layer 4 (envs, registration)"
    ]
    assert sorted(cycles(edges)) == [
        "sb3_wsis/controllers/base.py:5: sb3_wsis.controllers.base imports sb3_wsis.envs.joint, "
        "and envs leads back to controllers",
        "sb3_wsis/envs/joint.py:1: sb3_wsis.envs.joint imports sb3_wsis.controllers.base, "
        "and controllers leads back to envs",
        "sb3_wsis/plotting/__init__.py:1: sb3_wsis.plotting imports sb3_wsis.reproduce.report, "
        "and reproduce leads back to plotting",
        "sb3_wsis/reproduce/report.py:1: sb3_wsis.reproduce.report imports sb3_wsis.plotting, "
        "and plotting leads back to reproduce",
    ]
    (fake_package / "gadgets.py").write_text("")
    assert unplaced(edges, fake_package) == ["gadgets"]
