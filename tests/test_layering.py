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
    {"rigs"},
    {"calibration"},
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


def _package(path: pathlib.Path) -> str:
    """The package a module's relative imports start from."""
    mod = _module_name(path)
    return mod if path.name == "__init__.py" else mod.rpartition(".")[0]


def _from_base(pkg: str, node: ast.ImportFrom) -> str:
    """The absolute module of ``from ... import`` in package ``pkg`` (relative levels resolved)."""
    if not node.level:
        return node.module or ""
    base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1])
    return f"{base}.{node.module}" if node.module else base


def _imports(path: pathlib.Path) -> set[str]:
    """Absolute mjxleg modules imported by ``path`` (``from a import b`` counts a.b when it is a module)."""
    pkg = _package(path)
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "mjxleg")
        elif isinstance(node, ast.ImportFrom):
            base = _from_base(pkg, node)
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


# --- public names across modules ----------------------------------------------------------------------------------


def _module_aliases(path: pathlib.Path, tree: ast.Module) -> dict[str, str]:
    """Local names bound to mjxleg modules by ``import``/``from ... import`` in ``path``."""
    pkg = _package(path)
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "mjxleg":
                    out[a.asname or a.name.split(".")[0]] = a.name if a.asname else "mjxleg"
        elif isinstance(node, ast.ImportFrom):
            base = _from_base(pkg, node)
            for a in node.names:
                if base.split(".")[0] == "mjxleg" and _exists(f"{base}.{a.name}"):
                    out[a.asname or a.name] = f"{base}.{a.name}"
    return out


def private_uses(path: pathlib.Path, source: str | None = None) -> list[str]:
    """Uses in ``path`` of another mjxleg module's ``_name``: ``from m import _x`` or ``m._x`` (dunders allowed)."""
    source = path.read_text() if source is None else source
    tree = ast.parse(source)
    mod, pkg = _module_name(path), _package(path)
    aliases = _module_aliases(path, tree)
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = _from_base(pkg, node)
            if base.split(".")[0] != "mjxleg" or base == mod:
                continue
            bad += [f"{mod}:{node.lineno} from {base} import {a.name}" for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")]
        elif (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
              and isinstance(node.value, ast.Name) and aliases.get(node.value.id, mod) != mod):
            bad.append(f"{mod}:{node.lineno} {aliases[node.value.id]}.{node.attr}")
    return bad


def test_no_private_names_across_modules():
    """A name one module uses from another is public: no ``from m import _x``, no ``m._x`` (ast, every module)."""
    bad = [b for p in sorted(PKG.rglob("*.py")) for b in private_uses(p)]
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_private_name_checker_sees_both_forms():
    """Negative control: both forms are found in a module written for the purpose."""
    path = PKG / "sweeps" / "runner.py"
    src = "from mjxleg.sweeps.chunks import _hidden\nfrom mjxleg.sweeps import store\nstore._Secret\n"
    found = private_uses(path, src)
    assert len(found) == 2, found


# --- rooms ------------------------------------------------------------------------------------------------------

def test_rigs_and_viz_keep_to_their_rooms():
    """``rigs/`` imports nothing from calibration, studies or viz; ``viz/`` imports nothing from rigs."""
    bad = [f"{m} -> {d}" for m, deps in GRAPH.items() for d in deps
           if (_layer(m) == "rigs" and _layer(d) in ("calibration", "studies", "viz"))
           or (_layer(m) == "viz" and _layer(d) == "rigs")]
    assert not bad, "\n".join(sorted(bad))


# --- function size ----------------------------------------------------------------------------------------------

MAX_FUNCTION_LINES = 120  # lines of code, docstrings, comments and blank lines not counted


def code_lines(source: str, node: ast.AST) -> int:
    """Lines of code in ``node``: not blank, not a comment, not inside a docstring."""
    doc = set()
    for n in ast.walk(node):
        if (isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and n.body
                and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)
                and isinstance(n.body[0].value.value, str)):
            doc.update(range(n.body[0].lineno, n.body[0].end_lineno + 1))
    lines = source.splitlines()
    return sum(1 for i in range(node.lineno, node.end_lineno + 1)
               if i not in doc and lines[i - 1].strip() and not lines[i - 1].strip().startswith("#"))


def test_no_function_longer_than_the_limit():
    long = []
    for p in sorted(PKG.rglob("*.py")):
        src = p.read_text()
        for n in ast.walk(ast.parse(src)):
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and code_lines(src, n) > MAX_FUNCTION_LINES:
                long.append(f"{_module_name(p)}.{n.name}: {code_lines(src, n)} lines")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines of code:\n" + "\n".join(long)
