"""The Scenario's vocabulary is spelled out once: no module but the one that declares a choice writes its string.

Walks every ``mjxleg/**/*.py`` with ``ast`` and collects its string constants (f-string parts included;
module, class and function docstrings excluded); a constant equal to a choice value (a setup, front-end,
ligament set, engine, anthropometry, impact side or fracture criterion) outside the module that declares
that choice is an offender, reported as ``file:line``.  Code writes the member (``Setup.KAJZER``) instead.
"""

from __future__ import annotations

import ast
import dataclasses
import pathlib
import sys

import pytest

import mjxleg
from mjxleg import constants as C
from mjxleg.model import scenario as S
from mjxleg.model import vocabulary as V

PKG = pathlib.Path(mjxleg.__file__).resolve().parent
VOCABULARIES = (C.AnthropometryName, C.FrontendName, V.Setup, V.LigamentSet, V.Engine, V.Side, V.Fracture)
# Folders whose modules also use the same words in other meanings (matplotlib's "none", a study's output folder
# "isolated", the published tables' model labels, a "moment" plot kind, the "none" of no rupture): there a string
# counts where it stands for a Scenario choice (``role_literals``); everywhere else every such string counts.
DEFERRED = ("rigs", "studies", "viz", "calibration")


def _declarations() -> dict[str, set[pathlib.Path]]:
    """Choice value -> the files allowed to write it (the module of each vocabulary that has it)."""
    out: dict[str, set[pathlib.Path]] = {}
    for vocab in VOCABULARIES:
        path = pathlib.Path(sys.modules[vocab.__module__].__file__).resolve()
        for value in vocab.values():
            out.setdefault(value, set()).add(path)
    return out


DECLARED = _declarations()


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str)):
                ids.add(id(first.value))
    return ids


def offenders_in(source: str, path: pathlib.Path) -> list[tuple[int, str]]:
    """(line, value) of each string constant of ``source`` equal to a choice value ``path`` may not write."""
    tree = ast.parse(source)
    skip = _docstrings(tree)
    return sorted((node.lineno, node.value) for node in ast.walk(tree)
                  if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip
                  and node.value in DECLARED and path not in DECLARED[node.value])


FIELDS = {"setup", "frontend", "ligament_set", "engine", "anthropometry", "impact_side", "fracture"}

def _name(node):
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) and isinstance(node.slice.value, str):
        return node.slice.value
    return None

def _is_field(name):
    """A Scenario choice field's name, in any case, or its plural (``ANTHROPOMETRY``, ``setups``)."""
    return name is not None and (name.lower() in FIELDS or name.lower().removesuffix("s") in FIELDS)

def _strs(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [e for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
    return []

def role_literals(tree):
    """String constants used as a Scenario choice: keyword args, defaults and assignments named as a choice
    field, and comparisons with such a name."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and _is_field(node.arg):
            out += _strs(node.value)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(_is_field(_name(t)) for t in targets) and node.value is not None:
                out += _strs(node.value)
        elif isinstance(node, (ast.For, ast.comprehension)) and _is_field(_name(node.target)):
            out += _strs(node.iter)
        elif isinstance(node, ast.Compare):
            sides = [node.left] + node.comparators
            if any(_is_field(_name(s)) for s in sides):
                for s in sides:
                    out += _strs(s)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = a.posonlyargs + a.args
            for arg, d in zip(pos[len(pos) - len(a.defaults):], a.defaults):
                if _is_field(arg.arg):
                    out += _strs(d)
            for arg, d in zip(a.kwonlyargs, a.kw_defaults):
                if d is not None and _is_field(arg.arg):
                    out += _strs(d)
    return out


def role_offenders_in(source: str, path: pathlib.Path) -> list[tuple[int, str]]:
    """(line, value) of each choice string ``source`` uses as a Scenario choice, outside its declaration."""
    return sorted((c.lineno, c.value) for c in role_literals(ast.parse(source))
                  if c.value in DECLARED and path not in DECLARED[c.value])


def offenders(deferred: bool) -> list[str]:
    """``file:line: 'value'`` of every offender of the package, in the deferred folders or outside them."""
    out = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent)
        if (rel.parts[1] in DEFERRED) is not deferred:
            continue
        find = role_offenders_in if deferred else offenders_in
        out += [f"{rel}:{line}: {value!r}" for line, value in find(path.read_text(), path.resolve())]
    return out


def test_no_choice_literal_outside_its_declaration():
    bad = offenders(deferred=False)
    assert not bad, "choice strings written outside their declaration (write the member instead):\n" + "\n".join(bad)


def test_no_choice_literal_used_as_a_choice_in_rigs_studies_viz_calibration():
    bad = offenders(deferred=True)
    assert not bad, "choice strings written outside their declaration (write the member instead):\n" + "\n".join(bad)


def test_role_checker_sees_each_use_as_a_choice():
    """Negative control: keyword, default, assignment, comparison and loop uses are found; other meanings not."""
    path = PKG / "studies" / "x.py"
    src = ('FRONTEND = "shape1"\n'
           'def f(sc, anthropometry="cn50m"):\n'
           '    s = Scenario(setup="kajzer")\n'
           '    if sc.engine == "mjx": pass\n'
           '    for setup in ("isolated", "full_body"): pass\n'
           '    ax.plot(x, y, mfc="none")\n'
           '    out = folder / "isolated"\n')
    want = ["shape1", "cn50m", "kajzer", "mjx", "isolated", "full_body"]
    assert sorted(v for _, v in role_offenders_in(src, path)) == sorted(want)


def test_checker_sees_literals_and_skips_docstrings():
    """Negative control: a plain literal and an f-string part are found, docstrings are not."""
    src = ('"""kajzer"""\n'
           'def f(sc):\n'
           '    """setup "kajzer" only"""\n'
           '    return sc.setup == "kajzer" or f"{sc}" == f"x{sc}medial"\n'
           'x = "medial"\n')
    found = offenders_in(src, PKG / "elsewhere.py")
    assert found == [(4, "kajzer"), (4, "medial"), (5, "medial")], found   # "medial": an f-string's part
    assert offenders_in(src, pathlib.Path(V.__file__).resolve()) == []


def test_choice_values_are_unique_and_plain():
    values = [v for vocab in VOCABULARIES for v in vocab.values()]
    assert len(values) == len(set(values)), values
    assert all(type(v) is str for v in values)


def test_every_choice_field_of_scenario_has_its_vocabulary():
    fields = {f.name for f in dataclasses.fields(S.Scenario)}
    assert set(S.CHOICES) <= fields and set(S.RANGES) <= fields and set(S.FLAGS) <= fields
    declared = set(S.CHOICES) | set(S.RANGES) | set(S.FLAGS) | set(S.RUN_FIELDS) | {"param_set"}
    assert declared == fields, fields ^ declared
    assert S.CHOICES["anthropometry"].values() == tuple(sorted(C.ANTHROPOMETRIES))
    assert S.CHOICES["frontend"].values() == tuple(sorted(C.FRONTENDS))


def test_scenario_holds_plain_strings():
    """A member or its string gives the same Scenario, with the same repr (the trace-cache key) and hash."""
    a = S.Scenario(anthropometry=C.AnthropometryName.CN50M, setup=V.Setup.KAJZER, frontend=C.FrontendName.SHAPE2,
                   ligament_set=V.LigamentSet.LENHART2015, impact_side=V.Side.MEDIAL, fracture=V.Fracture.MOMENT,
                   engine=V.Engine.MJX)
    b = S.Scenario(anthropometry="cn50m", setup="kajzer", frontend="shape2", ligament_set="lenhart2015",
                   impact_side="medial", fracture="moment", engine="mjx")
    assert a == b and hash(a) == hash(b) and repr(a) == repr(b)
    assert all(type(getattr(a, name)) is str for name in S.CHOICES)
    assert all(type(getattr(S.Scenario(), name)) is str for name in S.CHOICES)   # the defaults too
    assert dataclasses.asdict(a) == dataclasses.asdict(b)


@pytest.mark.parametrize("field, value", [("setup", "flying"), ("engine", "warp"), ("fracture", "brittle"),
                                          ("ligament_set", "nope"), ("anthropometry", 3)])
def test_unknown_choice_names_the_field_and_the_values(field, value):
    with pytest.raises(mjxleg.ParamError) as e:
        S.Scenario(**{field: value})
    msg = str(e.value)
    assert msg.startswith(f"{field} must be one of") and repr(value) in msg
    assert all(repr(v) in msg for v in S.allowed(field)), msg
    assert "<" not in msg   # plain strings, no member reprs


def test_medial_impact_only_for_kajzer():
    assert S.Scenario(setup=V.Setup.KAJZER, impact_side=V.Side.MEDIAL).impact_side == "medial"
    with pytest.raises(mjxleg.ParamError, match="impact_side.*'medial' only for setup 'kajzer'"):
        S.Scenario(setup=V.Setup.FULL_BODY, impact_side=V.Side.MEDIAL)
