"""The package's import rules (its layers, see docs/architecture.md), checked on the source with ast:
no import is executed.

Every import of every module counts, at any depth: at the top, inside functions, under
``TYPE_CHECKING``. A module may import only from its own layer or a layer below; no two modules may
import each other, directly or round a longer circle; no module imports another module's private
(underscore) name, nor a private module from outside its package; the envs import numpy, gymnasium
and the standard library only.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "sb3_adelta"

# From the bottom up: a module may import from its own layer and the layers before it.
LAYERS = (
    "sb3_adelta.envs",
    "sb3_adelta.files",
    "sb3_adelta.control",
    "sb3_adelta.frontends",
    "sb3_adelta.registration",
    "sb3_adelta.linear",
    "sb3_adelta.learners",
    "sb3_adelta.evaluation",
    "sb3_adelta.rl_zoo",
    "sb3_adelta.zoo",
    "sb3_adelta.export",
    "sb3_adelta.experiments",
    "sb3_adelta.cli",
)
# The package face (sb3_adelta/__init__.py) is the public API, not a layer: it may import any layer,
# and no layer imports it.
FACE = PACKAGE
ENVS_MAY_IMPORT = frozenset({"numpy", "gymnasium"})

@dataclass(frozen=True)
class Import:
    """One imported thing: ``target`` is a module of the package or a top-level external name; ``name``
    is the attribute taken from it (``from target import name``), or None."""

    source: str
    target: str
    name: str | None
    line: int


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package by its dotted name (envs/ installs as sb3_adelta.envs)."""
    files = {}
    for folder, package in ((root / PACKAGE, PACKAGE), (root / "envs", f"{PACKAGE}.envs")):
        for path in sorted(folder.rglob("*.py")):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            files[".".join([package, *parts])] = path
    return files


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def parse_imports(module: str, path: Path, modules: set[str]) -> list[Import]:
    """The imports of one module, anywhere in it, resolved to modules of the package where they are."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if _is_package(path) else module.rpartition(".")[0]
    found = []
    aliases: dict[str, str] = {}  # local name -> package module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append(Import(module, _owner(alias.name, modules), None, node.lineno))
                if alias.name in modules:
                    aliases[alias.asname or alias.name.partition(".")[0]] = (
                        alias.name if alias.asname else alias.name.partition(".")[0])
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                if submodule in modules:
                    found.append(Import(module, submodule, None, node.lineno))
                    aliases[alias.asname or alias.name] = submodule
                else:
                    found.append(Import(module, _owner(base, modules), alias.name, node.lineno))
    # ``from pkg import mod`` then ``mod._private``: an attribute taken from an imported module.
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and node.attr.startswith("_") and not node.attr.startswith("__")):
            found.append(Import(module, aliases[node.value.id], node.attr, node.lineno))
    return found


def _owner(name: str, modules: set[str]) -> str:
    """The package module an import of ``name`` loads last (itself, or its closest package), or the
    top-level name of an external one."""
    parts = name.split(".")
    for end in range(len(parts), 0, -1):
        candidate = ".".join(parts[:end])
        if candidate in modules:
            return candidate
    return parts[0]


def layer_of(module: str, layers: tuple[str, ...] = LAYERS) -> int | None:
    for index, prefix in enumerate(layers):
        if module == prefix or module.startswith(prefix + "."):
            return index
    return None


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One circle per strongly connected component of more than one module (or a module importing
    itself), as the modules in import order with the first repeated at the end."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def connect(node: str) -> None:  # Tarjan's algorithm
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                connect(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == node:
                    break
            if len(component) > 1 or node in graph.get(node, ()):
                components.append(component)

    for node in sorted(graph):
        if node not in index:
            connect(node)
    return [_cycle_in(component, graph) for component in components]


def _cycle_in(component: set[str], graph: dict[str, set[str]]) -> list[str]:
    start = min(component)
    # Breadth-first from start back to start, inside the component: the shortest circle through it.
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for nxt in sorted(graph.get(node, ())):
                if nxt not in component:
                    continue
                if nxt == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if nxt not in previous:
                    previous[nxt] = node
                    following.append(nxt)
        frontier = following
    raise AssertionError("a strongly connected component without a circle")


def _is_private_module(module: str) -> bool:
    return any(part.startswith("_") and not part.startswith("__") for part in module.split("."))


def _package_of(module: str, modules: dict[str, bool]) -> str:
    return module if modules[module] else module.rpartition(".")[0]


def check(imports: list[Import], packages: dict[str, bool], layers: tuple[str, ...] = LAYERS) -> list[str]:
    """Every rule broken by ``imports``; ``packages`` maps each module of the package to whether it
    is a package (an ``__init__``)."""
    problems = []
    graph: dict[str, set[str]] = {module: set() for module in packages}
    for imp in imports:
        internal = imp.target in packages
        if internal and imp.target != imp.source:
            graph[imp.source].add(imp.target)
        if layer_of(imp.source, layers) == 0 and not internal:
            if imp.target not in ENVS_MAY_IMPORT and imp.target not in sys.stdlib_module_names:
                problems.append(f"envs import: {imp.source} imports {imp.target} (line {imp.line})")
        if not internal:
            continue
        if imp.source != FACE and imp.target == FACE:
            problems.append(f"face import: {imp.source} imports the package face {FACE} (line {imp.line})")
        source_layer, target_layer = layer_of(imp.source, layers), layer_of(imp.target, layers)
        if source_layer is not None and target_layer is not None and target_layer > source_layer:
            problems.append(f"upward import: {imp.source} ({layers[source_layer]}) imports {imp.target} "
                            f"({layers[target_layer]}, line {imp.line})")
        if imp.name is not None and imp.name.startswith("_") and not imp.name.startswith("__") \
                and imp.target != imp.source:
            problems.append(f"private name: {imp.source} imports {imp.name} from {imp.target}")
        if _is_private_module(imp.target):
            private = imp.target.split(".")
            owner = ".".join(private[: next(i for i, part in enumerate(private) if part.startswith("_"))])
            if not (_package_of(imp.source, packages) + ".").startswith(owner + "."):
                problems.append(f"private module: {imp.source} imports {imp.target} from outside {owner}")
    for cycle in find_cycles(graph):
        problems.append("import circle: " + " -> ".join(cycle))
    return sorted(set(problems))


def tree_problems(root: Path = ROOT) -> list[str]:
    files = module_files(root)
    names = set(files)
    imports = [imp for module, path in files.items() for imp in parse_imports(module, path, names)]
    return check(imports, {module: _is_package(path) for module, path in files.items()})


def test_the_package_keeps_the_import_rules():
    problems = tree_problems()
    assert problems == []


def test_every_module_is_seen_and_has_a_layer():
    files = module_files()
    assert "sb3_adelta.envs._autoreset" in files and "sb3_adelta.experiments.sweep" in files
    assert all(layer_of(module) is not None for module in files if module != FACE)
    imports = [imp for module, path in files.items() for imp in parse_imports(module, path, set(files))]
    # Imports inside functions are found (cli imports the sweep in its command).
    assert any(i.source == "sb3_adelta.cli" and i.target == "sb3_adelta.experiments.sweep" for i in imports)
    # Relative imports of the envs resolve to their modules.
    assert any(i.source == "sb3_adelta.envs.pendulum" and i.target == "sb3_adelta.envs.checks" for i in imports)


def _fake(tmp_path: Path, sources: dict[str, str]) -> list[str]:
    for name, text in sources.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    for package in ("sb3_adelta", "envs"):
        (tmp_path / package).mkdir(exist_ok=True)
        (tmp_path / package / "__init__.py").touch()
    return tree_problems(tmp_path)


def test_a_circle_is_found_and_named(tmp_path):
    problems = _fake(tmp_path, {
        "sb3_adelta/experiments/__init__.py": "",
        "sb3_adelta/experiments/a.py": "from sb3_adelta.experiments.b import f\n",
        "sb3_adelta/experiments/b.py": "def f():\n    from sb3_adelta.experiments import c\n",
        "sb3_adelta/experiments/c.py": "import sb3_adelta.experiments.a\n",
    })
    assert problems == ["import circle: sb3_adelta.experiments.a -> sb3_adelta.experiments.b -> "
                        "sb3_adelta.experiments.c -> sb3_adelta.experiments.a"]


def test_an_upward_import_is_found_even_when_hidden(tmp_path):
    problems = _fake(tmp_path, {
        "sb3_adelta/frontends/__init__.py": "",
        "sb3_adelta/frontends/w.py": ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                      "    from sb3_adelta.registration import Spec\n"),
        "sb3_adelta/registration.py": "Spec = 1\n",
        "sb3_adelta/linear/__init__.py": "",
        "sb3_adelta/linear/q.py": "class Q:\n    def f(self):\n        import sb3_adelta.learners.lspi\n",
        "sb3_adelta/learners/__init__.py": "",
        "sb3_adelta/learners/lspi.py": "X = 1\n",
    })
    assert problems == [
        "upward import: sb3_adelta.frontends.w (sb3_adelta.frontends) imports sb3_adelta.registration "
        "(sb3_adelta.registration, line 3)",
        "upward import: sb3_adelta.linear.q (sb3_adelta.linear) imports sb3_adelta.learners.lspi "
        "(sb3_adelta.learners, line 3)",
    ]


def test_private_names_and_modules_are_found(tmp_path):
    problems = _fake(tmp_path, {
        "envs/_hidden.py": "X = 1\n",
        "envs/plant.py": "from ._hidden import X\nfrom .checks import _check\n",
        "envs/checks.py": "def _check():\n    pass\n",
        "sb3_adelta/control/__init__.py": "",
        "sb3_adelta/control/c.py": ("from sb3_adelta.envs import _hidden\nfrom sb3_adelta.envs import checks\n"
                                    "checks._check()\n"),
    })
    assert problems == [
        "private module: sb3_adelta.control.c imports sb3_adelta.envs._hidden from outside sb3_adelta.envs",
        "private name: sb3_adelta.control.c imports _check from sb3_adelta.envs.checks",
        "private name: sb3_adelta.envs.plant imports _check from sb3_adelta.envs.checks",
    ]


def test_the_envs_import_numpy_gymnasium_and_the_stdlib_only(tmp_path):
    problems = _fake(tmp_path, {
        "envs/plant.py": ("import math\nimport numpy as np\nfrom gymnasium import spaces\n"
                          "def f():\n    import torch\n    from sb3_adelta.control import c\n"),
        "sb3_adelta/control/__init__.py": "",
        "sb3_adelta/control/c.py": "import torch\n",
    })
    assert problems == [
        "envs import: sb3_adelta.envs.plant imports torch (line 5)",
        "upward import: sb3_adelta.envs.plant (sb3_adelta.envs) imports sb3_adelta.control.c "
        "(sb3_adelta.control, line 6)",
    ]


def test_the_face_may_import_every_layer_and_no_layer_imports_it(tmp_path):
    problems = _fake(tmp_path, {
        "sb3_adelta/__init__.py": "from sb3_adelta.cli import main\n",
        "sb3_adelta/cli.py": "def main():\n    pass\n",
        "sb3_adelta/zoo.py": "from sb3_adelta import __version__\n",
    })
    assert problems == ["face import: sb3_adelta.zoo imports the package face sb3_adelta (line 1)"]


@pytest.mark.parametrize("graph, expected", [
    ({"a": {"b"}, "b": set()}, []),
    ({"a": {"a"}}, [["a", "a"]]),
    ({"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": {"e"}, "e": {"d"}}, [["d", "e", "d"], ["a", "b", "c", "a"]]),
])
def test_find_cycles(graph, expected):
    assert find_cycles(graph) == expected
