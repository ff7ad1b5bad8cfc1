"""Property-based fuzzing of data/: mutated shipped files load sanely or are refused cleanly.

hypothesis mutates one shipped data file at a time: it deletes keys,
duplicates keys, swaps units, and puts non-finite, huge, negative, nested,
wrongly typed and non-UTF-8 values in.  The invariant: ``load_parameters``
either returns parameters whose every value lies in the physical range the
schema declares (checked here attribute by attribute, not through the
loader), or raises a one-line ``ParameterError`` that names a data file;
never anything else, and never slower than 2 s a case.  A few CLI runs check
that the report never exits 0 with a non-finite number in its JSON.
"""
import contextlib
import io
import json
import math
import shutil
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from nutrunner_helpers.loading.parameters import DATA_DIR, ParameterError, load_parameters, load_values
from nutrunner_helpers.loading.schema import MOTOR_FILE, QUANTITIES, VALUE_FILES

# Every shipped data file, by its path under data/ (motors/4490H.yaml ...); the template is no data.
FILES = sorted(p.relative_to(DATA_DIR).as_posix() for p in DATA_DIR.rglob("*.yaml") if p.stem != "TEMPLATE")
SHIPPED = {name: (DATA_DIR / name).read_text(encoding="utf-8") for name in FILES}
DOCS = {name: yaml.safe_load(text) for name, text in SHIPPED.items()}
load_parameters()     # warm up pint and pydantic once, so the 2 s deadline times the loader only

UNITS = ["Hz", "1/minute", "minute^-1", "rpm", "min⁻¹", "1/min", "rad/s", "V", "mV", "mNm", "N*m",
         "ms", "%", "", "kg*m^2", "gcm²", "GPa", "μH", "Ω", "rad", "1e400*V", "9**9**9*V",
         "(((((V)))))", "V" * 100, "degC", "N m", "__class__", "V/0", "m^99"]
HOSTILE = [math.inf, -math.inf, math.nan, 1e308, -1e308, 1e300, -1.0, -1e9, 0, 0.0, 1e-300, 10 ** 30,
           [1, 2], [], [[[[[[1]]]]]], {"a": 1}, None, "text", "1e-6", True,
           [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]


def _paths(node, prefix=()):
    """Every (path, value) below ``node``; mapping keys and list items alike."""
    yield prefix, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _set(doc, path, value):
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _delete(doc, path):
    node = doc
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]


def _copy(doc):
    return yaml.safe_load(yaml.safe_dump(doc, allow_unicode=True))


@st.composite
def mutations(draw):
    """(file name, bytes of the mutated file, what was done)."""
    fname = draw(st.sampled_from(FILES))
    doc = _copy(DOCS[fname])
    paths = [p for p, _ in _paths(doc) if p]
    kind = draw(st.sampled_from(["delete", "duplicate", "unit", "value", "value", "encoding"]))
    if kind == "unit" and not any(p[-1] in ("unit", "si_unit", "display_unit") for p in paths):
        kind = "value"                                 # course.yaml has no units
    if kind == "delete":
        path = draw(st.sampled_from(paths))
        _delete(doc, path)
        return fname, yaml.safe_dump(doc, allow_unicode=True).encode(), f"delete {path}"
    if kind == "duplicate":
        lines = SHIPPED[fname].splitlines()
        keyed = [i for i, ln in enumerate(lines) if ":" in ln and not ln.lstrip().startswith("#")]
        i = draw(st.sampled_from(keyed))
        lines.insert(i + 1, lines[i])
        return fname, ("\n".join(lines) + "\n").encode(), f"duplicate line {i + 1}"
    if kind == "unit":
        units = [p for p in paths if p[-1] in ("unit", "si_unit", "display_unit")]
        path = draw(st.sampled_from(units))
        unit = draw(st.sampled_from(UNITS))
        _set(doc, path, unit)
        return fname, yaml.safe_dump(doc, allow_unicode=True).encode(), f"unit {path} = {unit!r}"
    if kind == "value":
        leaves = [p for p in paths if not isinstance(_get(doc, p), (dict, list)) or p[-1] == "value"]
        path = draw(st.sampled_from(leaves))
        value = draw(st.sampled_from(HOSTILE) | st.floats(allow_nan=True, allow_infinity=True)
                     | st.integers(-10 ** 6, 10 ** 6))
        _set(doc, path, value)
        return fname, yaml.safe_dump(doc, allow_unicode=True).encode(), f"value {path} = {value!r:.40}"
    codec = draw(st.sampled_from(["latin-1", "utf-16", "utf-16-le", "cp1252"]))
    text = SHIPPED[fname] + "# Größe, Elastizitätsmodul\n"
    return fname, text.encode(codec, errors="replace"), f"encoding {codec}"   # Ω has no latin-1 byte


def _get(doc, path):
    node = doc
    for p in path:
        node = node[p]
    return node


def _in_range(q, x) -> bool:
    """The declared range (the table's bounds), checked here independently of the loader's code."""
    if not (isinstance(x, float) and math.isfinite(x)):
        return False
    return q.lower <= x and (x < q.upper if q.hi_open else x <= q.upper)


def assert_physical(params, value_files=None) -> None:
    """Every loaded value lies in the declared physical range (or is finite, for report claims).

    ``value_files`` are the files :func:`load_values` reads (by name), when they were loaded.
    """
    objects = {MOTOR_FILE: params.motor, "drivetrain.yaml": params.drivetrain,
               "screw.yaml": params.screw, "battery.yaml": params.battery, "tool.yaml": params.tool,
               "materials.yaml": params.materials}
    for fname, sections in QUANTITIES.items():
        if fname in VALUE_FILES and value_files is None:
            continue
        if fname not in objects and fname != "tasks.yaml" and fname not in VALUE_FILES:
            continue            # read by their own loaders (thread_M8.yaml: load_bolt; capability.yaml)
        for section, keys in sections.items():
            for key, q in keys.items():
                if fname == "tasks.yaml":
                    value = params.tasks[section][key]
                elif fname in VALUE_FILES:
                    value = value_files[fname].values[section][q.attr]
                else:
                    value = getattr(objects[fname], q.attr)
                    if value is None and fname == MOTOR_FILE:
                        continue                   # an optional row the sheet does not print
                values = value if q.series else (value,)
                assert all(_in_range(q, float(v)) for v in values), (fname, section, key, value)
    lim = params.tasks["limits"]
    assert lim["voltage_min"] < lim["voltage_max"]
    for rr in params.report.values():
        assert math.isfinite(rr.value) and math.isfinite(rr.printed) and rr.tolerance >= 0


def _write(tmp: Path, fname: str, data: bytes) -> Path:
    d = tmp / "data"
    if d.exists():
        shutil.rmtree(d)
    shutil.copytree(DATA_DIR, d)
    (d / fname).write_bytes(data)
    return d


# Each case must take < 2 s of CPU time.  It is measured with time.process_time
# inside the test rather than hypothesis' wall-clock ``deadline``: on a 2-core
# machine shared by several jobs, wall time swings 10x with the load (a 0.4 s
# case measured 6.7 s) and the suite would fail at random.
CASE_CPU_S = 2.0


@settings(max_examples=60, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                 HealthCheck.data_too_large])
@given(mutations())
def test_mutated_data_loads_physically_or_is_refused(tmp_path, mutation):
    fname, data, what = mutation
    d = _write(tmp_path, fname, data)
    t0 = time.process_time()
    try:
        params = load_parameters(data_dir=d)
        value_files = {f: load_values(f, d) for f in VALUE_FILES}
    except ParameterError as exc:
        assert time.process_time() - t0 < CASE_CPU_S, what
        msg = str(exc)
        assert "\n" not in msg, (what, msg)
        named = fname in msg or (fname in ("tool.yaml", "motors/4490H.yaml") and "tasks.yaml" in msg) or (
            fname == "motors/4490H.yaml" and "drivetrain.yaml" in msg)      # J1 = rotor + gears' share
        assert named, (what, msg)
        return
    assert time.process_time() - t0 < CASE_CPU_S, what
    assert_physical(params, value_files)


def test_the_invariant_check_can_fail(params):
    """assert_physical is not vacuous: a value outside its range trips it."""
    import dataclasses

    assert_physical(params)
    bad = dataclasses.replace(params, screw=dataclasses.replace(params.screw, mu=1.5))
    with pytest.raises(AssertionError):
        assert_physical(bad)


# -- a few CLI runs: never exit 0 with a non-finite number in the report -----------
def _numbers(node):
    if isinstance(node, float):
        yield node
    elif isinstance(node, dict):
        for v in node.values():
            yield from _numbers(v)
    elif isinstance(node, list):
        for v in node:
            yield from _numbers(v)


@pytest.mark.parametrize("fname,old,new", [
    ("screw.yaml", "{value: 200,", "{value: .inf,"),
    ("motors/4490H.yaml", '"024B": 0.22,', '"024B": 1e400,'),
    ("tasks.yaml", "{value: 0.22,", "{value: .nan,"),
    ("drivetrain.yaml", "{value: 739,", "{value: 1e-320,"),
])
def test_cli_never_exits_0_with_non_finite_numbers(tmp_path, fname, old, new):
    from nutrunner_helpers.__main__ import main

    text = SHIPPED[fname]
    assert old in text
    d = _write(tmp_path, fname, text.replace(old, new, 1).encode())
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["report", "--format", "json", "--data", str(d)])
    if rc == 0:
        assert all(math.isfinite(x) for x in _numbers(json.loads(out.getvalue())))
    else:
        assert rc == 2 and out.getvalue() == "" and len(err.getvalue().strip().splitlines()) == 1
        assert fname in err.getvalue()
