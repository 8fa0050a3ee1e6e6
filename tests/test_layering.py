"""The package's import graph: lower layers never import higher ones, and no module cycle.

Walks every module's ``import`` statements with ``ast`` (function-level imports included, since a
lazy import is still a dependency).  The layers, lowest first, are ``LAYERS``; a module may import
its own layer and those below.  Reference: the layering of ``docs/architecture.md``.
"""

import ast
import pathlib

import pytest

PKG = pathlib.Path(__file__).resolve().parent.parent / "mjxleg"
LAYERS = [
    {"constants", "errors"},
    {"model"},
    {"injury"},
    {"physics"},
    {"rollout"},
    {"sweeps"},
    {"calibration"},
    {"rigs"},
    {"viz"},
    {"studies"},
    {"entry"},
    {"bench", "gradcheck", "cli", "__init__"},
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: pathlib.Path) -> set[str]:
    """Absolute mjxleg modules imported by ``path`` (``from a import b`` counts a.b when it is a module)."""
    mod = _module_name(path)
    pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "mjxleg")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            if base.split(".")[0] != "mjxleg":
                continue
            for a in node.names:
                sub = f"{base}.{a.name}"
                out.add(sub if _exists(sub) else base)
    return out


def _exists(mod: str) -> bool:
    p = PKG.parent.joinpath(*mod.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _layer(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


GRAPH = {_module_name(p): _imports(p) for p in sorted(PKG.rglob("*.py"))}


def test_every_module_has_a_layer():
    missing = sorted({_layer(m) for m in GRAPH} - set(RANK))
    assert not missing, f"modules outside LAYERS: {missing}"


def test_no_upward_import():
    bad = [f"{m} -> {d}" for m, deps in GRAPH.items() for d in deps
           if _layer(m) in RANK and _layer(d) in RANK and RANK[_layer(d)] > RANK[_layer(m)]]
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def _cycle(graph) -> list[str] | None:
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph.get(n, ())):
            if d == n or d not in graph:
                continue
            # a package's __init__ re-exporting its own modules is not a cycle with them
            if n.startswith(d + ".") and d in graph:
                continue
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                c = visit(d)
                if c:
                    return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            c = visit(n)
            if c:
                return c
    return None


def test_no_import_cycle():
    c = _cycle(GRAPH)
    assert c is None, "import cycle: " + " -> ".join(c)


@pytest.mark.parametrize("graph, expect", [({"a": {"b"}, "b": {"a"}}, True), ({"a": {"b"}, "b": set()}, False)])
def test_cycle_finder_sees_a_cycle(graph, expect):
    """Negative control: the checker itself finds a two-module cycle."""
    assert (_cycle(graph) is not None) is expect
