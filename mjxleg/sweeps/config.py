"""Study configuration files (TOML): scenario, plan (grid or sampling), base parameters, run options.

A configuration is read with ``tomllib`` and validated whole before any work starts: an unknown
key, a value of the wrong type or out of its physical range, an empty or duplicated axis, a bad
scenario value, an unreadable file or a chunk size of 0 raises :class:`ConfigError` naming the
key, the value, the allowed range and the line of the file.

Schema (every table is optional except the plan: exactly one of ``[grid]`` or ``[sampling]``)::

    name = "my study"                      # free label (optional)
    description = "..."                    # (optional)

    [scenario]                             # Scenario fields (static: a change recompiles)
    anthropometry = "us50m"                # us50m | cn50m
    setup = "isolated"                     # isolated | standing | full_body | kajzer
    frontend = "shape1"                    # shape0 .. shape3
    ligament_set = "vivaplus"              # vivaplus | wittek2000 | lenhart2015
    ankle_locked = false
    timestep = 1e-4                        # s, [1e-6, 1e-3]
    duration = 0.05                        # s, (0, 1]
    impact_side = "lateral"                # lateral | medial (setup kajzer only)
    fracture = "none"                      # none | force_duration | moment
    engine = "tree"                        # tree | mjx
    param_set = "seed004_fullbody"         # assumed | seed004_fullbody (mjxleg.model.paramsets)

    [grid]                                 # full factorial over the axes (SI, Params names)
    butt_mass = [0.0, 2.0, 4.0]            # a list of values ...
    speed = {start = 8.0, stop = 12.0, num = 3}   # ... or an inclusive linspace

    [sampling]                             # or a sampling plan over ranges
    method = "lhs"                         # factorial | lhs | sobol
    n = 256                                # variants (lhs, sobol)
    levels = 5                             # points per axis (factorial only)
    seed = 0                               # lhs, sobol (default 0)
    [sampling.ranges]
    bumper_height = [0.40, 0.55]           # name = [lo, hi], SI

    [base]                                 # Params overrides every variant starts from (SI)
    lig_stiffness_scale = 1.2

    [run]
    chunk_size = 64                        # variants per chunk and per compiled call (Scenario.batch_size)
    record = ["part_force", "knee_shear"]  # time histories to save (Scenario CHANNELS)
    record_every = 10                      # steps between records

Values are SI and named as ``Params`` fields; ``mjxleg.model.params.RANGES`` gives each unit and
range, and the bumper and lower-stiffener heights are also bounded by the scenario's hip height.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import re
import tomllib
import warnings
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from mjxleg.errors import ParamError, allowed_range
from mjxleg.model import params as P
from mjxleg.model import scenario as S

DEFAULT_CHUNK = 64   # [run] chunk_size when absent: variants per chunk and per compiled call (Scenario.batch_size)
TOP_KEYS = ("name", "description", "scenario", "grid", "sampling", "base", "run")


def _scenario_schema() -> Mapping[str, tuple]:
    """[scenario] key -> ("choice", allowed) | ("bool",) | ("number", Range), for every Scenario field but the
    [run] ones, in field order, from the Scenario's own declarations (``scenario.CHOICES``, ``RANGES``, ``FLAGS``;
    the choices of ``param_set`` are the parameter sets)."""
    out = {}
    for f in dataclasses.fields(S.Scenario):
        if f.name in S.RANGES:
            out[f.name] = ("number", S.RANGES[f.name])
        elif f.name in S.FLAGS:
            out[f.name] = ("bool",)
        elif f.name not in S.RUN_FIELDS:
            out[f.name] = ("choice", S.allowed(f.name))   # a KeyError here: a Scenario field without a declaration
    return out


SCENARIO_SCHEMA: Mapping[str, tuple] = _scenario_schema()
SAMPLING_METHODS = ("factorial", "lhs", "sobol")
SAMPLING_KEYS = ("method", "n", "levels", "seed", "ranges")
RUN_KEYS = ("chunk_size", "record", "record_every")
LINSPACE_KEYS = ("start", "stop", "num")


class ConfigError(ParamError):
    """A study configuration is invalid.

    Attributes:
      path: the file (or ``None`` for a config given as a dict or text).
      line: the 1-based line of the offending key in the file (``None`` when unknown).
      key: the dotted key, e.g. ``"grid.butt_mass"``.
      value: the offending value.
    """

    def __init__(self, message: str, *, path=None, line: int | None = None, key: str | None = None,
                 value: Any = None):
        where = str(path) if path is not None else "<config>"
        if line is not None:
            where += f", line {line}"
        super().__init__(f"{where}: {message}")
        self.path, self.line, self.key, self.value = path, line, key, value


@dataclasses.dataclass(frozen=True, eq=False)
class StudyConfig:
    """A validated study configuration.

    Attributes:
      path: the file it was read from (``None`` for a dict or text).
      text: the raw TOML text (``""`` for a dict).
      data: the parsed TOML.
      name: the ``name`` label (default: the file stem).
      scenario: the :class:`~mjxleg.model.scenario.Scenario` (with the ``[run]`` record channels).
      plan: one row per variant, columns are ``Params`` field names (SI), in variant order.
      base: the ``[base]`` overrides (SI).
      chunk_size: variants per compiled call.
      method: ``"grid"``, ``"factorial"``, ``"lhs"`` or ``"sobol"``.
      seed: the sampling seed (lhs, sobol), else ``None``.
    """

    path: Path | None
    text: str
    data: dict
    name: str
    scenario: S.Scenario
    plan: pd.DataFrame
    base: dict
    chunk_size: int
    method: str
    seed: int | None

    @property
    def n_variants(self) -> int:
        return len(self.plan)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_variants // self.chunk_size)

    def base_params(self) -> P.Params:
        """The Params every variant starts from: the scenario's defaults with ``[base]`` applied."""
        p = P.default_params(self.scenario.frontend, self.scenario.param_set)
        return p.replace(**self.base) if self.base else p

    def record_dict(self) -> dict:
        """What ``run.json`` keeps of this config: the file, its text and sha256, and the parsed data."""
        return {"file": str(self.path) if self.path is not None else None,
                "sha256": hashlib.sha256(self.text.encode()).hexdigest() if self.text else None,
                "text": self.text or None, "parsed": self.data}

    def summary(self) -> str:
        """A few lines saying what a run of this config would do."""
        sc = self.scenario
        lines = [f"{self.name}: {self.n_variants} variants ({self.method}"
                 + (f", seed {self.seed}" if self.seed is not None else "") + f") in {self.n_chunks} chunk(s) "
                 f"of {self.chunk_size}",
                 f"  scenario: {sc.anthropometry}, {sc.setup}, {sc.frontend}, {sc.ligament_set}, "
                 f"timestep {sc.timestep:g} s, duration {sc.duration:g} s ({sc.nstep} steps)"]
        for col in self.plan.columns:
            v = self.plan[col].to_numpy()
            unit = P.RANGES[col][2]
            lines.append(f"  axis {col}: {len(np.unique(v))} values in [{v.min():g}, {v.max():g}] {unit}")
        for k, v in self.base.items():
            lines.append(f"  base {k} = {v if not isinstance(v, list) else '(curve)'}")
        if sc.record:
            lines.append(f"  record: {', '.join(sc.record)} every {sc.record_every} steps ({sc.nrec} samples)")
        return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# Reading
# ----------------------------------------------------------------------------------------------
def load_config(path: str | Path) -> StudyConfig:
    """Read and validate a TOML study configuration.

    Args:
      path: the ``.toml`` file.

    Returns:
      A :class:`StudyConfig`.

    Raises:
      ConfigError: the file cannot be read or parsed, or any key or value is invalid; raised
        before anything is built or simulated.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ConfigError(f"cannot read the config file: {e.strerror or e}", path=path) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"the config file is not UTF-8 text ({e.reason} at byte {e.start})", path=path) from None
    return parse_config(text, path=path)


def parse_config(source: str | Mapping, *, path: str | Path | None = None) -> StudyConfig:
    """Validate a configuration given as TOML text or as an already parsed mapping.

    Raises:
      ConfigError: as :func:`load_config`.
    """
    if isinstance(source, str):
        text = source
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise _decode_error(e, text, path) from None
    elif isinstance(source, Mapping):
        text, data = "", _plain(source)
    else:
        raise ConfigError(f"a config must be TOML text or a mapping, got {type(source).__name__}", path=path)
    return _Validator(text, path).run(data)


def _plain(m):
    if isinstance(m, Mapping):
        return {str(k): _plain(v) for k, v in m.items()}
    if isinstance(m, (list, tuple)):
        return [_plain(v) for v in m]
    return m


def _decode_error(e: tomllib.TOMLDecodeError, text: str, path) -> ConfigError:
    msg = str(e)
    m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
    line = int(m.group(1)) if m else (text.count("\n") + 1 if "end of document" in msg else None)
    base = re.sub(r"\s*\(at (line \d+, column \d+|end of document)\)", "", msg)
    src = text.splitlines()[line - 1].strip() if line and line <= len(text.splitlines()) else ""
    if base.startswith("Cannot overwrite a value") or base.startswith("Cannot declare"):
        key = _key_of_line(src) or src
        first = _first_line_of_key(text, key, before=line) if key else None
        also = f" (first given on line {first})" if first else ""
        return ConfigError(f"duplicate key {key!r}: {src!r} repeats a key or table already given{also}; "
                           f"each key, and each grid axis, may be given once", path=path, line=line, key=key,
                           value=src)
    return ConfigError(f"not valid TOML: {base}" + (f": {src!r}" if src else ""), path=path, line=line)


def _key_of_line(src: str) -> str | None:
    m = re.match(r'^\[\[?\s*([^\]]+?)\s*\]\]?$', src)
    if m:
        return m.group(1)
    m = re.match(r'^\s*("([^"]+)"|\'([^\']+)\'|[A-Za-z0-9_.\-]+)\s*=', src)
    if m:
        return m.group(2) or m.group(3) or m.group(1)
    return None


def _first_line_of_key(text: str, key: str, before: int | None) -> int | None:
    for i, raw in enumerate(text.splitlines(), 1):
        if before is not None and i >= before:
            return None
        if _key_of_line(_strip_comment(raw).strip()) == key:
            return i
    return None


def _strip_comment(line: str) -> str:
    out, quote = [], None
    for ch in line:
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            break
        out.append(ch)
    return "".join(out)


def locate(text: str, table: tuple[str, ...], key: str | None = None) -> int | None:
    """1-based line of ``key`` in ``[table]`` (or of the table's header when ``key`` is None).

    Searches the raw text: the key inside its table first, then a dotted form (``grid.butt_mass``,
    ``ranges.speed``) or an inline-table entry anywhere, then the table header.
    """
    if not text:
        return None
    lines = [_strip_comment(s).strip() for s in text.splitlines()]
    cur: tuple[str, ...] = ()
    header = None
    for i, s in enumerate(lines, 1):
        m = re.match(r'^\[\s*([^\[\]]+?)\s*\]$', s)
        if m:
            cur = tuple(p.strip().strip("\"'") for p in m.group(1).split("."))
            if cur == table and header is None:
                header = i
                if key is None:
                    return i
            continue
        if key is not None and cur == table and _key_of_line(s) == key:
            return i
    if key is None:
        # a table given as a dotted key or an inline table: `grid.x = ...` / `grid = {...}`
        for i, s in enumerate(lines, 1):
            k = _key_of_line(s)
            if k and (k == ".".join(table) or k.startswith(".".join(table) + ".")):
                return i
        return None
    dotted = ".".join((*table, key))
    pat = re.compile(r'(^|[\s{,."\'])' + re.escape(key) + r'["\']?\s*=')
    for i, s in enumerate(lines, 1):
        if _key_of_line(s) == dotted or (_key_of_line(s) or "").endswith("." + key):
            return i
    for i, s in enumerate(lines, 1):
        if pat.search(s):
            return i
    return header


# ----------------------------------------------------------------------------------------------
# Validation
# ----------------------------------------------------------------------------------------------
def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _type_name(v) -> str:
    return {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(v), type(v).__name__)


def _allowed_param(name: str, hip: float | None) -> str:
    lo, hi, unit, incl = P.field_range(name, hip)
    return allowed_range(lo, hi, unit, low_open=not incl)


def _suggest(key: str, known) -> str:
    close = difflib.get_close_matches(key, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


class _Validator:
    def __init__(self, text: str, path):
        self.text, self.path = text, path
        self.hip: float | None = None

    # -- error helpers
    def err(self, msg: str, table: tuple[str, ...], key: str | None = None, value: Any = None) -> ConfigError:
        line = locate(self.text, table, key)
        dotted = ".".join((*table, key)) if key is not None else ".".join(table) or None
        return ConfigError(msg, path=self.path, line=line, key=dotted, value=value)

    def where(self, table, key) -> str:
        return f"[{'.'.join(table)}] {key}" if table else key

    def table(self, data: dict, name: str) -> dict | None:
        if name not in data:
            return None
        t = data[name]
        if not isinstance(t, dict):
            raise self.err(f"{name} must be a table ([{name}]), got {_type_name(t)} {t!r}", (), name, t)
        return t

    def unknown(self, t: dict, table: tuple[str, ...], allowed, hint: Mapping[str, str] | None = None):
        for k, v in t.items():
            if k not in allowed:
                extra = (hint or {}).get(k) or _suggest(k, allowed)
                raise self.err(f"unknown key {self.where(table, k)} = {v!r}{extra}; allowed keys: "
                               f"{', '.join(allowed)}", table, k, v)

    def param_value(self, table, key, v, what: str = "") -> float:
        """One scalar value of a Params field, type- and range-checked."""
        if not _is_number(v):
            raise self.err(f"{self.where(table, key)}{what} = {v!r} has the wrong type ({_type_name(v)}); expected a "
                           f"number in {_allowed_param(key, self.hip)}", table, key, v)
        try:
            P.check_field(key, float(v), self.hip)
        except ParamError as e:
            raise self.err(f"{self.where(table, key)}{what}: {e}", table, key, v) from None
        return float(v)

    def param_key(self, table, key, v):
        if key in P.CURVE_FIELDS and table == ("base",):
            return
        if key not in P.SCALAR_FIELDS:
            hint = " (a force-penetration curve; give it in [base] as [[penetrations m], [forces N]])" \
                if key in P.CURVE_FIELDS else _suggest(key, P.SCALAR_FIELDS)
            raise self.err(f"unknown parameter {self.where(table, key)} = {v!r}{hint}; known parameters: "
                           f"{', '.join(P.SCALAR_FIELDS)}", table, key, v)

    def integer(self, table, key, v, lo: int, hi: int | None = None) -> int:
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(f"{self.where(table, key)} = {v!r} has the wrong type ({_type_name(v)}); expected an "
                           f"integer {rng}", table, key, v)
        if v < lo or (hi is not None and v > hi):
            raise self.err(f"{self.where(table, key)} = {v!r} is out of range; allowed: an integer {rng}",
                           table, key, v)
        return v

    # -- sections
    def run(self, data: dict) -> StudyConfig:
        self.unknown(data, (), TOP_KEYS)
        for k in ("name", "description"):
            if k in data and not isinstance(data[k], str):
                raise self.err(f"{k} = {data[k]!r} has the wrong type ({_type_name(data[k])}); expected a string",
                               (), k, data[k])
        sc_kw = self.scenario(self.table(data, "scenario") or {})
        run_t = self.table(data, "run") or {}
        self.unknown(run_t, ("run",), RUN_KEYS)
        chunk = self.integer(("run",), "chunk_size", run_t["chunk_size"], 1) if "chunk_size" in run_t \
            else DEFAULT_CHUNK
        record = self.record(run_t)
        try:
            scenario = S.Scenario(**sc_kw, record=record, record_every=1, batch_size=chunk)
        except ParamError as e:
            raise self.err(str(e), ("scenario",)) from None
        if "record_every" in run_t:
            every = self.integer(("run",), "record_every", run_t["record_every"], 1, scenario.nstep)
        else:
            every = max(1, min(10, scenario.nstep))
        scenario = dataclasses.replace(scenario, record_every=every)
        self.hip = scenario.hip_height

        grid_t, samp_t = self.table(data, "grid"), self.table(data, "sampling")
        if grid_t is not None and samp_t is not None:
            raise self.err("give either [grid] (full factorial over listed values) or [sampling] (a plan over "
                           "ranges), not both", ("sampling",))
        if grid_t is None and samp_t is None:
            raise ConfigError("no plan: give a [grid] table (axis = [values]) or a [sampling] table "
                              "(method, n, [sampling.ranges])", path=self.path, line=None)
        if grid_t is not None:
            plan, axes_table, method, seed = self.grid(grid_t), ("grid",), "grid", None
        else:
            plan, method, seed = self.sampling(samp_t)
            axes_table = ("sampling", "ranges")
        base = self.base(self.table(data, "base") or {}, axes_table, list(plan.columns), scenario.frontend)
        name = data.get("name") or (Path(self.path).stem if self.path is not None else "study")
        return StudyConfig(path=Path(self.path) if self.path is not None else None, text=self.text, data=data,
                           name=name, scenario=scenario, plan=plan, base=base, chunk_size=chunk, method=method,
                           seed=seed)

    def scenario(self, t: dict) -> dict:
        hint = {"record": " (record belongs in [run])", "record_every": " (record_every belongs in [run])"}
        self.unknown(t, ("scenario",), tuple(SCENARIO_SCHEMA), hint)
        out = {}
        for k, v in t.items():
            spec = SCENARIO_SCHEMA[k]
            where = self.where(("scenario",), k)
            if spec[0] == "choice":
                if not isinstance(v, str):
                    raise self.err(f"{where} = {v!r} has the wrong type ({_type_name(v)}); expected a string, "
                                   f"one of {', '.join(spec[1])}", ("scenario",), k, v)
                if v not in spec[1]:
                    raise self.err(f"unknown {k} {v!r} in [scenario]{_suggest(v, spec[1])}; allowed: "
                                   f"{', '.join(spec[1])}", ("scenario",), k, v)
            elif spec[0] == "bool":
                if not isinstance(v, bool):
                    raise self.err(f"{where} = {v!r} has the wrong type ({_type_name(v)}); expected true or false",
                                   ("scenario",), k, v)
            else:
                rng = spec[1]
                if not _is_number(v):
                    raise self.err(f"{where} = {v!r} has the wrong type ({_type_name(v)}); expected a number in "
                                   f"{rng}", ("scenario",), k, v)
                if v not in rng:
                    raise self.err(f"{where} = {v!r} is out of range; allowed range {rng}", ("scenario",), k, v)
                v = float(v)
            out[k] = v
        return out

    def record(self, t: dict) -> tuple:
        if "record" not in t:
            return ()
        v = t["record"]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise self.err(f"[run] record = {v!r} has the wrong type ({_type_name(v)}); expected an array of channel "
                           f"names from: {', '.join(S.CHANNELS)}", ("run",), "record", v)
        seen = set()
        for ch in v:
            if ch not in S.CHANNELS:
                raise self.err(f"unknown channel {ch!r} in [run] record{_suggest(ch, S.CHANNELS)}; known channels: "
                               f"{', '.join(S.CHANNELS)}", ("run",), "record", ch)
            if ch in seen:
                raise self.err(f"channel {ch!r} is listed twice in [run] record", ("run",), "record", ch)
            seen.add(ch)
        return tuple(v)

    def axis_values(self, key, v) -> np.ndarray:
        table = ("grid",)
        where = self.where(table, key)
        if isinstance(v, dict):
            self.unknown(v, table + (key,), LINSPACE_KEYS)
            missing = [k for k in LINSPACE_KEYS if k not in v]
            if missing:
                raise self.err(f"{where} = {v!r} lacks {', '.join(missing)}; a range axis is "
                               "{start = lo, stop = hi, num = n}", table, key, v)
            lo = self.param_value(table, key, v["start"], ".start")
            hi = self.param_value(table, key, v["stop"], ".stop")
            num = v["num"]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise self.err(f"{where}.num = {num!r} must be an integer >= 1 (the number of values)", table, key, v)
            if num > 1 and not lo < hi:
                raise self.err(f"{where} = {v!r}: start must be < stop", table, key, v)
            return np.linspace(lo, hi, num)
        if not isinstance(v, list):
            raise self.err(f"{where} = {v!r} has the wrong type ({_type_name(v)}); expected an array of numbers in "
                           f"{_allowed_param(key, self.hip)} or {{start, stop, num}}", table, key, v)
        if not v:
            raise self.err(f"{where} = [] is empty: an axis needs at least one value", table, key, v)
        vals = [self.param_value(table, key, x, f"[{i}]") for i, x in enumerate(v)]
        dup = [x for x, c in zip(*np.unique(vals, return_counts=True)) if c > 1]
        if dup:
            raise self.err(f"{where} lists the value {dup[0]:g} twice (a factorial grid would run it twice)",
                           table, key, v)
        return np.asarray(vals, dtype=float)

    def grid(self, t: dict) -> pd.DataFrame:
        if not t:
            raise self.err("[grid] is empty: give at least one axis, e.g. butt_mass = [0.0, 2.0]", ("grid",))
        axes = {}
        for k, v in t.items():
            self.param_key(("grid",), k, v)
            axes[k] = self.axis_values(k, v)
        return factorial(axes)

    def sampling(self, t: dict):
        table = ("sampling",)
        self.unknown(t, table, SAMPLING_KEYS)
        if "method" not in t:
            raise self.err(f"[sampling] needs method = one of {', '.join(SAMPLING_METHODS)}", table)
        method = t["method"]
        if not isinstance(method, str) or method not in SAMPLING_METHODS:
            raise self.err(f"unknown [sampling] method = {method!r}; allowed: {', '.join(SAMPLING_METHODS)}",
                           table, "method", method)
        ranges = t.get("ranges")
        if ranges is None:
            raise self.err("[sampling] needs a [sampling.ranges] table: name = [lo, hi]", table)
        if not isinstance(ranges, dict):
            raise self.err(f"[sampling] ranges = {ranges!r} has the wrong type ({_type_name(ranges)}); expected a "
                           "table [sampling.ranges] of name = [lo, hi]", table, "ranges", ranges)
        rt = ("sampling", "ranges")
        if not ranges:
            raise self.err("[sampling.ranges] is empty: give at least one axis, e.g. butt_mass = [0.0, 7.0]", rt)
        bounds = {}
        for k, v in ranges.items():
            self.param_key(rt, k, v)
            if not (isinstance(v, list) and len(v) == 2):
                raise self.err(f"{self.where(rt, k)} = {v!r} has the wrong type ({_type_name(v)}); expected "
                               f"[lo, hi] within {_allowed_param(k, self.hip)}", rt, k, v)
            lo = self.param_value(rt, k, v[0], "[0]")
            hi = self.param_value(rt, k, v[1], "[1]")
            if not lo < hi:
                raise self.err(f"{self.where(rt, k)} = {v!r}: lo must be < hi", rt, k, v)
            bounds[k] = (lo, hi)
        seed = None
        if method == "factorial":
            if "n" in t:
                raise self.err(f"[sampling] n = {t['n']!r}: a factorial plan takes levels = points per axis, "
                               "not n", table, "n", t["n"])
            if "levels" not in t:
                raise self.err("[sampling] method = \"factorial\" needs levels = points per axis (>= 1)", table)
            levels = self.integer(table, "levels", t["levels"], 1)
            plan = factorial({k: np.linspace(lo, hi, levels) for k, (lo, hi) in bounds.items()})
        else:
            if "levels" in t:
                raise self.err(f"[sampling] levels = {t['levels']!r} is for method = \"factorial\"; "
                               f"{method} takes n", table, "levels", t["levels"])
            if "n" not in t:
                raise self.err(f"[sampling] method = {method!r} needs n = number of variants (>= 1)", table)
            n = self.integer(table, "n", t["n"], 1)
            seed = self.integer(table, "seed", t["seed"], 0) if "seed" in t else 0
            plan = sample(method, bounds, n, seed)
        return plan, method, seed

    def base(self, t: dict, axes_table, axes, frontend) -> dict:
        out = {}
        for k, v in t.items():
            self.param_key(("base",), k, v)
            if k in axes:
                line_axis = locate(self.text, axes_table, k)
                raise self.err(f"duplicate axis {k!r}: given in [{'.'.join(axes_table)}]"
                               + (f" (line {line_axis})" if line_axis else "") + " and in [base]; give it once",
                               ("base",), k, v)
            if k in P.CURVE_FIELDS:
                ok = (isinstance(v, list) and len(v) == 2 and all(isinstance(r, list) for r in v)
                      and all(_is_number(x) for r in v for x in r))
                if not ok:
                    raise self.err(f"[base] {k} = {v!r} has the wrong type; expected [[penetrations m], [forces N]]",
                                   ("base",), k, v)
                try:
                    P.validate(P.default_params(frontend).replace(**{k: v}), self.hip)
                except ParamError as e:
                    raise self.err(f"[base] {k}: {e}", ("base",), k, v) from None
                out[k] = v
            else:
                out[k] = self.param_value(("base",), k, v)
        return out


# ----------------------------------------------------------------------------------------------
# Plans
# ----------------------------------------------------------------------------------------------
def factorial(axes: Mapping[str, Any]) -> pd.DataFrame:
    """Full factorial over ``axes`` (name -> values); the last axis varies fastest."""
    names = list(axes)
    vals = [np.asarray(axes[k], dtype=float).ravel() for k in names]
    mesh = np.meshgrid(*vals, indexing="ij")
    return pd.DataFrame({k: m.ravel() for k, m in zip(names, mesh)})


def sample(method: str, ranges: Mapping[str, tuple[float, float]], n: int, seed: int = 0) -> pd.DataFrame:
    """A Latin hypercube (``"lhs"``) or scrambled Sobol (``"sobol"``) plan of ``n`` points.

    Args:
      method: ``"lhs"`` or ``"sobol"``.
      ranges: name -> (lo, hi), SI.
      n: number of points.  Sobol balance needs a power of 2; other ``n`` take the first ``n`` points.
      seed: the generator seed; the same seed gives the same plan.

    Returns:
      DataFrame, one column per name, values in ``[lo, hi]``.
    """
    from scipy.stats import qmc

    names = list(ranges)
    d = len(names)
    if method == "lhs":
        u = qmc.LatinHypercube(d, rng=seed).random(n)
    elif method == "sobol":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "balance properties ... power of 2"
            u = qmc.Sobol(d, scramble=True, rng=seed).random(n)
    else:
        raise ParamError(f"unknown sampling method {method!r}; allowed: lhs, sobol")
    lo = np.array([ranges[k][0] for k in names], dtype=float)
    hi = np.array([ranges[k][1] for k in names], dtype=float)
    x = np.clip(qmc.scale(u, lo, hi), lo, hi)
    return pd.DataFrame({k: x[:, i] for i, k in enumerate(names)})

