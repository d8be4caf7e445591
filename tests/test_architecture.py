"""The package's architecture holds: layers import only downward, and no
module imports itself back through others (design.md's layout).

The imports are read with ``ast`` from the source files, every import
statement included (those inside functions too), so a lazy import that
goes upward or closes a cycle is caught as well.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from support import modules

#: Lowest layer first; a module may import its own layer or lower ones. The
#: error types, the argument checks, the file rules and the progress bars share
#: the bottom one;
#: ``python -m underact`` runs the top one.
LAYERS = (("exceptions", "_checks", "_files", "_progress"), "_kernels", "model", "planning", "control", "analysis",
          "simulation", "studies", "viz", ("apps", "__main__"))
RANK = {name: index for index, layer in enumerate(LAYERS) for name in ((layer,) if isinstance(layer, str) else layer)}


def imported(name: str, path: Path, known: set[str]) -> set[str]:
    """The underact modules that module ``name`` imports."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if alias.name.split(".")[0] == "underact"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "underact":
                continue
            for alias in node.names:  # "from package import submodule" imports the submodule
                found.add(f"{source}.{alias.name}" if f"{source}.{alias.name}" in known else source)
    return found - {name}


def layer(name: str) -> int | None:
    parts = name.split(".")
    return RANK.get(parts[1]) if len(parts) > 1 else None  # the package itself is above every layer


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    found = modules()
    return {name: imported(name, path, set(found)) for name, path in found.items()}


def test_every_module_belongs_to_a_layer(graph):
    for name in graph:
        if name != "underact":
            assert layer(name) is not None, f"{name} is in no layer of {LAYERS}"


def test_no_module_imports_from_a_higher_layer(graph):
    upward = [(name, other) for name, others in graph.items() for other in others
              if layer(name) is not None and (layer(other) is None or layer(other) > layer(name))]
    assert not upward, "upward imports: " + "; ".join(f"{a} imports {b}" for a, b in upward)


def test_no_import_cycles(graph):
    cycles = _cycles(graph)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join([*cycle, cycle[0]]) for cycle in cycles)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in graph.get(node, ()):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


def test_the_checks_catch_what_they_are_for():
    """A cycle and an upward import, built by hand, are found."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert layer("underact.model.system") < layer("underact.control.lqr")
    assert layer("underact.exceptions") == layer("underact._checks") == layer("underact._files") == 0
