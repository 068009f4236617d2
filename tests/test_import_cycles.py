"""No import cycles between the modules of the Python packages (ARCHITECTURE.md).

A package's ``__init__`` re-exports its modules, so it is left out: the check is
between the modules themselves.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = [(ROOT / "modeler", "modeler"), (ROOT / "formats/python/mimic_formats", "mimic_formats")]


def _imports(path, package):
    """The sibling modules `path` imports (relative, or absolute within `package`)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level == 1 and node.module:
            out.add(node.module.split(".")[0])
        elif node.level == 1:
            out.update(a.name for a in node.names)
        elif node.level == 0 and node.module and node.module.startswith(package + "."):
            out.add(node.module.split(".")[1])
    return out


def _cycle(edges):
    """One cycle of the graph, as a list of modules, or None."""
    state = {}

    def visit(v, path):
        state[v] = "open"
        for w in sorted(edges.get(v, ())):
            if state.get(w) == "open":
                return path[path.index(w) :] + [w]
            if w not in state:
                found = visit(w, [*path, w])
                if found:
                    return found
        state[v] = "done"
        return None

    for v in sorted(edges):
        if v not in state:
            found = visit(v, [v])
            if found:
                return found
    return None


@pytest.mark.parametrize(("folder", "package"), PACKAGES, ids=[p for _, p in PACKAGES])
def test_no_import_cycles(folder, package):
    modules = {p.stem: p for p in folder.glob("*.py") if p.stem != "__init__"}
    assert len(modules) > 5, f"{folder}: only {len(modules)} modules found"
    edges = {m: _imports(p, package) & set(modules) for m, p in modules.items()}
    assert _cycle(edges) is None, f"{package}: import cycle {' -> '.join(_cycle(edges))}"


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
