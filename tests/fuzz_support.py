"""The entry-point contract and the Hypothesis strategies of the fuzzing harness (issue 9).

The contract, for every entry point and every input: the exit code is 0, 1 or 2; on 1 and 2
stderr holds at most one line; no traceback ever; on 2 the output path does not exist
afterwards (bad input is refused before any work); files outside the output path are
untouched. ``tests/test_fuzz_entry_points.py`` runs it bounded in CI; ``tests/fuzz_long.py``
runs it for longer and counts cases and failures.

Strategies generate configs (the default config with hostile values laid over it, or hostile
YAML text), sweep files, CSV roads, option values and plugin controllers with hostile
behaviours. Valid inputs are kept cheap (episodes of at most 0.3 s) so that a case costs tenths
of a second.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import io
import itertools
import math
import pathlib
import sys

import yaml
from hypothesis import strategies as st

_COUNTER = itertools.count()
RECORDED: list[str] = []  # violations, when the caller records instead of asserting (fuzz_long)
RECORD_ALL = False        # fuzz_long: record every violation and go on, instead of failing the example
CASES = {"tried": 0}


# --- the contract ---------------------------------------------------------------------------------

def _snapshot(root: pathlib.Path, skip: pathlib.Path) -> dict[str, str]:
    state = {}
    for path in sorted(root.rglob("*")):
        if path == skip or skip in path.parents or "__pycache__" in path.parts:
            continue
        state[str(path.relative_to(root))] = (
            hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() and not path.is_symlink() else "dir")
    return state


def check_contract(module: str, argv: list[str], sandbox: pathlib.Path, out: pathlib.Path,
                   record: bool = False) -> int | None:
    """Runs ``module``'s ``main(argv)`` in-process and checks the contract (module text).

    ``sandbox`` holds the inputs; ``out`` (inside it) is the output path, which must not exist yet.
    Returns the exit code. Raises AssertionError on a violation, or records it when ``record``.
    """
    from controllers import registry

    assert not out.exists()
    CASES["tried"] += 1
    record = record or RECORD_ALL
    before = _snapshot(sandbox, out)
    saved = dict(registry._CLASSES), dict(registry._LAZY)
    err, printed = io.StringIO(), io.StringIO()
    problem, code = None, None
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(printed):
            code = importlib.import_module(module).main(argv)
    except BaseException as error:  # noqa: BLE001 - anything escaping main is a violation
        problem = f"{type(error).__name__} escaped main: {' '.join(str(error).split())[:200]}"
    finally:
        registry._CLASSES.clear(), registry._CLASSES.update(saved[0])
        registry._LAZY.clear(), registry._LAZY.update(saved[1])
    text = err.getvalue()
    lines = [line for line in text.splitlines() if line.strip()]
    if problem is None:
        if code not in (0, 1, 2):
            problem = f"exit code {code!r}"
        elif "Traceback" in text:
            problem = f"a traceback on stderr: {lines[0][:200] if lines else ''}"
        elif code in (1, 2) and len(lines) > 1:
            problem = f"{len(lines)} lines on stderr for exit {code}: {' | '.join(lines)[:300]}"
        elif code == 2 and out.exists():
            problem = "exit 2 (bad input) left the output path behind"
        elif _snapshot(sandbox, out) != before:
            problem = "a file outside the output path changed"
    if problem is not None:
        shown = " ".join(repr(a)[:120] for a in argv)
        message = f"{module} {shown}: {problem}"
        if not record:
            raise AssertionError(message)
        RECORDED.append(message)
    return code


def fresh(sandbox: pathlib.Path, name: str) -> pathlib.Path:
    """A path in ``sandbox`` that no earlier example used."""
    return sandbox / f"{name}-{next(_COUNTER)}"


def write(sandbox: pathlib.Path, name: str, text: str | bytes) -> pathlib.Path:
    path = fresh(sandbox, "in") / name
    path.parent.mkdir(parents=True)
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    return path


# --- values ---------------------------------------------------------------------------------------

HOSTILE_FLOATS = [0.0, -0.0, -1.0, 1e-300, 5e-324, 1e-9, 1e9, 1e12, 1e20, 1e300, 1.7976931348623157e308,
                  math.inf, -math.inf, math.nan]
HOSTILE_INTS = [0, -1, 1, 2**31, 2**32 - 1, 2**32, 2**63 - 1, 2**63, 2**64, 10**20, 10**400, -(10**30)]
HOSTILE_TEXT = ["", " ", "\x00", "1e9", "2.5e+3", "nan", ".inf", "null", "~", "yes", "[", "{", "&a", "*a", "!!binary",
                "!!python/object:os.system", "x" * 300, "é", "\ud800", "a\nb", "line\r\n", "../../etc/passwd", "/dev/zero", "-", "--help"]

scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70), st.sampled_from(HOSTILE_INTS),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(HOSTILE_FLOATS),
    st.text(max_size=12), st.sampled_from(HOSTILE_TEXT))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.one_of(st.text(max_size=8), st.integers()), inner, max_size=4)),
    max_leaves=12)


def _dotted_paths(data, prefix=""):
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        yield dotted
        if isinstance(value, dict):
            yield from _dotted_paths(value, dotted + ".")


def _default_data() -> dict:
    from sim.config import DEFAULT_CONFIG_PATH, read_yaml

    return read_yaml(DEFAULT_CONFIG_PATH)


DEFAULT_KEYS = None


def config_keys() -> list[str]:
    global DEFAULT_KEYS
    if DEFAULT_KEYS is None:
        DEFAULT_KEYS = sorted(_dotted_paths(_default_data()))
    return DEFAULT_KEYS


keys = st.one_of(st.deferred(lambda: st.sampled_from(config_keys())),
                 st.text(alphabet="abcdefghijklmnopqrstuvwxyz_.0123456789", min_size=1, max_size=20))


def _nest(dotted: str, value):
    data = value
    for part in reversed(dotted.split(".")):
        data = {part: data}
    return data


def yaml_text(value) -> str:
    """``value`` as YAML (any Python value safe_dump can write; else its repr, itself YAML-ish)."""
    try:
        return yaml.safe_dump(value, default_flow_style=True, allow_unicode=True)
    except (yaml.YAMLError, ValueError, TypeError, UnicodeEncodeError):
        return repr(value)


_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
HOSTILE_YAML = [
    "[" * 5000 + "]" * 5000, "a: " + "{a: " * 3000 + "1" + "}" * 3000, _BOMB, "a: &a [*a]\n", "? [a]\n: 1\n",
    "1: 2\n", "plant: {m1: 1" + "0" * 400 + "}\n", "run: {seed: 1" + "0" * 5000 + "}\n", "- 1\n- 2\n", "just text",
    "plant:\n  m1: 1.0\n  m1: 2.0\n", "%YAML 1.1\n---\na: 1\n--- \nb: 2\n", "\t\tplant: {m1: 1}", "!!set {a, b}",
    "plant: !!binary aGVsbG8=\n", "plant: {m1: 2001-12-14}\n", "<<: {run: {seed: 1}}\n", "",
]

# Short, valid settings laid under every generated config, so that a config the fuzz leaves valid
# runs in tenths of a second.
CHEAP = {"simulation": {"duration_s": 0.05}}


@st.composite
def config_texts(draw) -> str:
    """A config file: the default with hostile values at a few keys, or hostile YAML text."""
    kind = draw(st.sampled_from(["mutated", "mutated", "mutated", "hostile", "random", "bytes"]))
    if kind == "hostile":
        return draw(st.sampled_from(HOSTILE_YAML))
    if kind == "random":
        return yaml_text(draw(values))
    if kind == "bytes":
        return draw(st.binary(max_size=64)).decode("latin-1")
    data = dict(CHEAP)
    for _ in range(draw(st.integers(1, 3))):
        key = draw(keys)
        value = draw(values)
        if key.startswith("simulation.duration_s") and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = value if not 0.3 < abs(value) < 1e6 else 0.05  # valid lengths stay cheap
        if key.startswith("simulation.timestep_s") and isinstance(value, (int, float)) and 0 < value < 1e-4:
            value = 1e-7  # below the bound: refused, never a 50,000-step episode
        data = _merge(data, _nest(key, value))
    return yaml_text(data)


def _merge(base: dict, over: dict) -> dict:
    merged = dict(base)
    for key, value in over.items():
        merged[key] = _merge(merged[key], value) if isinstance(merged.get(key), dict) and isinstance(value, dict) \
            else value
    return merged


def set_options() -> st.SearchStrategy[list[str]]:
    """``--set key=value`` options with hostile keys and values."""
    value_text = st.one_of(st.builds(lambda v: yaml_text(v).strip().removesuffix("..."), scalars),
                           st.sampled_from(HOSTILE_TEXT), st.sampled_from(HOSTILE_YAML[:8]))
    option = st.builds(lambda k, v: f"{k}={v}", keys, value_text)
    return st.lists(st.one_of(option, st.sampled_from(HOSTILE_TEXT)), max_size=3).map(
        lambda items: [part for item in items for part in ("--set", item)])


def number_text(cheap_max: float | None = None) -> st.SearchStrategy[str]:
    """An option's number as typed: hostile floats, ints, or words; valid ones at most ``cheap_max``."""
    def cheap(x):  # a valid size that would take minutes becomes a cheap one; beyond 1e7 the limits refuse
        return cheap_max if cheap_max is not None and cheap_max < x < 1e7 else x

    floats = st.floats(allow_nan=True, allow_infinity=True).map(cheap)
    return st.one_of(floats.map(repr), st.sampled_from([repr(x) for x in HOSTILE_FLOATS]),
                     st.sampled_from(HOSTILE_TEXT), st.integers(-(10**25), 10**25).map(
                         lambda n: str(n) if cheap(n) == n else repr(cheap(n))))


def seed_text() -> st.SearchStrategy[str]:
    return st.one_of(st.integers(0, 2**32 - 1).map(str), st.integers(-(2**70), 2**70).map(str), st.sampled_from([str(v) for v in HOSTILE_INTS]),
                     st.sampled_from(HOSTILE_TEXT))


# --- CSV roads -------------------------------------------------------------------------------------

@st.composite
def csv_texts(draw) -> str:
    cell = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(
        ["1e308", "-1e308", "1e-300", "nan", "inf", "", "x", "distance_m", "#"]), st.integers(-10, 10).map(str))
    kind = draw(st.sampled_from(["rows", "rows", "grid", "binary"]))
    if kind == "binary":
        return draw(st.binary(max_size=40)).decode("latin-1")
    if kind == "grid":  # mostly valid: increasing distances, hostile heights
        count = draw(st.integers(0, 8))
        step = draw(st.sampled_from([1e-300, 1e-6, 0.25, 1.0, 1e300]))
        heights = draw(st.lists(cell, min_size=count, max_size=count))
        return "distance_m,height_m\n" + "".join(f"{i * step!r},{h}\n" for i, h in enumerate(heights))
    rows = draw(st.lists(st.lists(cell, min_size=0, max_size=4), max_size=8))
    return "\n".join(",".join(row) for row in rows) + "\n"


# --- sweep files ------------------------------------------------------------------------------------

@st.composite
def sweep_texts(draw) -> str:
    data = {"controllers": draw(st.one_of(st.just(["pid"]), st.just(["passive", "pid"]), st.just("all"), values)),
            "duration_s": draw(st.one_of(st.just(0.05), st.sampled_from(HOSTILE_FLOATS), values))}
    if draw(st.booleans()):
        data["seeds"] = draw(st.one_of(st.lists(st.integers(0, 3), min_size=1, max_size=2, unique=True),
                                       st.lists(st.sampled_from(HOSTILE_INTS), max_size=2), values))
    if draw(st.booleans()):
        count = draw(st.sampled_from([1, 2, 3, 10**6, 10**12, 0, -1, 2.5, "3"]))
        kind = draw(st.sampled_from(["values", "grid", "uniform", "normal", "bogus"]))
        spec = {"values": [0.1, -0.1], "grid": [0.0, 0.1, count], "uniform": [-0.1, 0.1], "normal": [0.0, 0.1],
                "bogus": draw(values)}[kind]
        group = {"name": draw(st.one_of(st.just("g"), values)), "m1": {kind: spec}}
        if kind in ("uniform", "normal"):
            group["draws"] = count
        data["plants"] = [group]
    if draw(st.booleans()):
        data["roads"] = draw(st.one_of(st.just({"step": {}}), st.just({"bump": {"speed_m_s": [5.0, 10.0]}}),
                                       st.dictionaries(st.sampled_from(["step", "bump", "iso", "csv", "bogus"]),
                                                       values, max_size=2)))
    for _ in range(draw(st.integers(0, 2))):
        data = _merge(data, _nest(draw(st.sampled_from(
            ["description", "base_config", "duration_s", "controllers", "seeds", "plants", "roads", "bogus"])),
            draw(values)))
    if draw(st.integers(0, 9)) == 0:
        return draw(st.sampled_from(HOSTILE_YAML))
    return yaml_text(data)


# --- plugin controllers ------------------------------------------------------------------------------

RETURNS = ["0.0", "1.0", "float('nan')", "float('inf')", "object()", "{'F': 1.0}", "[1.0]", "'1.0'", "None", "10**400",
           "1+2j", "True", "__import__('numpy').array([1.0, 2.0])", "__import__('numpy').float32(3.0)", "-1e308"]
RAISES_IN = ["nowhere", "__init__", "reset", "__call__", "__post_init__", "import", "abstract"]
RAISED = ["RuntimeError('boom')", "RuntimeError('two\\nlines')", "ValueError('bad')", "TypeError('bad')", "ZeroDivisionError()", "KeyError('k')",
          "MemoryError()", "RecursionError()", "SystemExit(0)", "SystemExit(3)", "OSError(28, 'No space left on device')"]


@st.composite
def plugin_sources(draw) -> tuple[str, str]:
    """(controller name, module source) of a plugin controller with one hostile behaviour."""
    name = f"fuzz{next(_COUNTER)}"
    returns = draw(st.sampled_from(RETURNS))
    where = draw(st.sampled_from(RAISES_IN))
    raised = draw(st.sampled_from(RAISED))
    throw = f"raise {raised}"
    lines = ["from dataclasses import dataclass", "from controllers import Controller, register",
             throw if where == "import" else "", "", f"@register({name!r})", "class C(Controller):"]
    if where == "__post_init__":
        lines += ["    @dataclass(frozen=True)", "    class Params:", "        gain: float = 1.0",
                  "        def __post_init__(self):", f"            {throw}"]
    if where == "__init__":
        lines += ["    def __init__(self, *args, **kwargs):", f"        {throw}"]
    if where == "reset":
        lines += ["    def reset(self):", f"        {throw}"]
    if where != "abstract":
        lines += ["    def __call__(self, observation):", f"        {throw if where == '__call__' else ''}",
                  f"        return {returns}"]
    else:
        lines += ["    pass"]
    return name, "\n".join(lines) + "\n"
