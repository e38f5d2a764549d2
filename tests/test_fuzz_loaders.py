"""Property-based tests: no input makes a loader raise anything but the tool's own user errors.

Inputs: random YAML text; the shipped problem and robot files mutated field by field (a value
replaced by a random one, a key deleted or added, a line dropped or doubled) and with random
``key=value`` overrides; the shipped gait CSV and catalog CSV rows mutated cell by cell. Each is
fed to the public loader (:func:`biped_ocp.api.load`, i.e. :func:`biped_ocp.spec.loader.load_problem`
plus the build-time checks of catalog keys and gait data that ``validate`` runs; :func:`load_robot`;
:func:`biped_ocp.reference.load_gait_csv` and :func:`~biped_ocp.reference.running_reference`,
:func:`biped_ocp.catalog.load_catalog`), which must either return or raise a
:class:`biped_ocp.errors.UserError`.

The default run draws 3750 inputs (derandomized: the same ones every run, no example
database written); the ``slow`` variants draw ten times as many with other seeds.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from biped_ocp.api import load as load_problem  # load_problem + the build-time checks validate runs
from biped_ocp.errors import UserError
from biped_ocp.spec.loader import load_robot

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))
ROBOT = ROOT / "problems" / "robots" / "biobiped1.yaml"
GAIT = ROOT / "biped_ocp" / "data" / "gait" / "running_mean_cycle.csv"
CATALOG = ROOT / "catalogs"

# examples per property in the default run: 3750 in all, about a minute on the 2 shared cores
# (problem and robot files are the slow ones: ruamel's round-trip parser is pure Python)
EXAMPLES = {"yaml": 1500, "problem": 150, "robot": 300, "override": 100, "gait": 900, "running": 200,
            "catalog": 600}
SLOW_FACTOR = 10
_COUNTER = itertools.count()


def _settings(kind: str, slow: bool = False):
    return settings(max_examples=EXAMPLES[kind] * (SLOW_FACTOR if slow else 1), deadline=None, database=None,
                    derandomize=not slow, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def _fresh(work: Path, name: str) -> Path:
    """A new file name per example (the catalog caches per path)."""
    return work / f"{next(_COUNTER)}_{name}"


def _expect_user_error_only(fn, *args, **kwargs) -> None:
    try:
        fn(*args, **kwargs)
    except UserError as exc:
        assert str(exc).strip(), "a user error without a message"


# --------------------------------------------------------------------------------------------
# values and text

_NASTY_TEXT = ["", " ", "~", "null", "yes", "no", "on", "1e400", "-1e400", ".nan", ".inf", "0x1F", "0o17", "1_000",
               "2021-13-45", "12:30:00", "310007", "hip", "knee", "robots/biobiped1.yaml", "../../etc/passwd", "/",
               ".", "..", "über", "跳跃", "\x00", "\u202e", "a" * 300, "&a", "*a", "!!binary", "<<", "{", "[", "- x",
               "kind", "hopping", "running", "box", "cylinder"]

scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(min_value=-10**6, max_value=10**6), st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 5e-324, 1e-9, 1e12, 0.5, 1.0, 2.0, 60.0, 61.0, 1e6]),
    st.text(max_size=20), st.sampled_from(_NASTY_TEXT),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                      st.dictionaries(st.one_of(st.text(max_size=8),
                                                                                st.sampled_from(_NASTY_TEXT)),
                                                                      inner, max_size=4)), max_leaves=12)

_YAML_ALPHABET = st.sampled_from(list("abkz019 -_.:,{}[]&*!|>'\"%@`#?<=\n\t\\~+") + ["\n  ", "\n- ", ": ", "&a ",
                                                                                      "*a", "<<: ", "---\n",
                                                                                      "!!str ", "!!python/object ",
                                                                                      "? ", "é", "\ufeff"])
yaml_text = st.lists(_YAML_ALPHABET, max_size=80).map("".join)


def _dump(data: Any) -> str:
    """Data -> YAML text, one value per line (JSON is YAML 1.2; json is fast, ruamel's dumper is not)."""
    return json.dumps(data, indent=1, allow_nan=True, ensure_ascii=False, default=str)


def _plain(path: Path) -> Any:
    return YAML(typ="safe", pure=True).load(path.read_text(encoding="utf-8"))


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every location in a plain YAML tree, containers before their items."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.extend(_paths(v, prefix + (i,)))
    return out


def _mutate(data: Any, choice: int, op: str, value: Any, key: str) -> Any:
    """One mutation of a copy of ``data`` at its ``choice``-th location."""
    import copy

    data = copy.deepcopy(data)
    locs = _paths(data)
    loc = locs[choice % len(locs)]
    if not loc:
        return value if op == "replace" else data
    parent = data
    for k in loc[:-1]:
        parent = parent[k]
    last = loc[-1]
    if op == "replace":
        parent[last] = value
    elif op == "delete":
        del parent[last]
    elif op == "add" and isinstance(parent, dict):
        parent[key] = value
    elif op == "add":
        parent.insert(last, value)
    elif op == "wrap":
        parent[last] = [parent[last]]
    elif op == "duplicate" and isinstance(parent, list):
        parent.append(copy.deepcopy(parent[last]))
    return data


mutation = st.tuples(st.integers(min_value=0, max_value=10**6),
                     st.sampled_from(["replace", "replace", "replace", "delete", "add", "wrap", "duplicate"]),
                     values, st.one_of(st.sampled_from(["name", "kind", "mass_kg", "links", "contacts", "robot",
                                                        "extra", "n_harmonics", "output_step_s"]),
                                       st.text(max_size=6)))


def _text_mutation(text: str, choice: int, op: str, insert: str) -> str:
    lines = text.splitlines(keepends=True)
    if not lines:
        return insert
    i = choice % len(lines)
    if op == "drop":
        del lines[i]
    elif op == "double":
        lines.insert(i, lines[i])
    elif op == "insert":
        pos = (choice // len(lines)) % (len(lines[i]) + 1)
        lines[i] = lines[i][:pos] + insert + lines[i][pos:]
    elif op == "truncate":
        return "".join(lines)[: choice % (len(text) + 1)]
    return "".join(lines)


text_mutation = st.tuples(st.integers(min_value=0, max_value=10**6),
                          st.sampled_from(["drop", "double", "insert", "truncate"]),
                          st.one_of(yaml_text, st.sampled_from(_NASTY_TEXT)))


def _absolute_robot(data: Any) -> Any:
    if isinstance(data, dict) and isinstance(data.get("robot"), str):
        data = dict(data, robot=str(ROOT / "problems" / data["robot"]))
    return data


_PROBLEM_DATA = [_absolute_robot(_plain(p)) for p in PROBLEMS]
_ROBOT_DATA = _plain(ROBOT)


# --------------------------------------------------------------------------------------------
# YAML


def _random_yaml(work: Path, text: str) -> None:
    path = _fresh(work, "random.yaml")
    path.write_text(text, encoding="utf-8")
    _expect_user_error_only(load_problem, path)
    _expect_user_error_only(load_robot, path)


@_settings("yaml")
@given(text=yaml_text)
def test_random_yaml_text(work, text):
    _random_yaml(work, text)


@pytest.mark.slow
@_settings("yaml", slow=True)
@given(text=st.one_of(yaml_text, st.text(max_size=400)))
def test_random_yaml_text_slow(work, text):
    _random_yaml(work, text)


# --------------------------------------------------------------------------------------------
# problem and robot files


def _problem(work: Path, which: int, mutations: list, text_op: tuple | None, inline_robot: bool) -> None:
    data = _PROBLEM_DATA[which % len(_PROBLEM_DATA)]
    if inline_robot:
        data = dict(data, robot=_ROBOT_DATA)
    for m in mutations:
        data = _mutate(data, *m)
    try:
        text = _dump(data)
    except (TypeError, ValueError):  # a value JSON cannot write (a tuple key) is no input
        return
    if text_op is not None:
        text = _text_mutation(text, *text_op)
    path = _fresh(work, "problem.yaml")
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _expect_user_error_only(load_problem, path)


@_settings("problem")
@given(which=st.integers(0, 2), mutations=st.lists(mutation, min_size=1, max_size=3),
       text_op=st.none() | text_mutation, inline_robot=st.booleans())
def test_mutated_problem_files(work, which, mutations, text_op, inline_robot):
    _problem(work, which, mutations, text_op, inline_robot)


@pytest.mark.slow
@_settings("problem", slow=True)
@given(which=st.integers(0, 2), mutations=st.lists(mutation, min_size=1, max_size=6),
       text_op=st.none() | text_mutation, inline_robot=st.booleans())
def test_mutated_problem_files_slow(work, which, mutations, text_op, inline_robot):
    _problem(work, which, mutations, text_op, inline_robot)


def _robot(work: Path, mutations: list, text_op: tuple | None) -> None:
    data = _ROBOT_DATA
    for m in mutations:
        data = _mutate(data, *m)
    try:
        text = _dump(data)
    except (TypeError, ValueError):  # a value JSON cannot write is no input
        return
    if text_op is not None:
        text = _text_mutation(text, *text_op)
    path = _fresh(work, "robot.yaml")
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _expect_user_error_only(load_robot, path)


@_settings("robot")
@given(mutations=st.lists(mutation, min_size=1, max_size=3), text_op=st.none() | text_mutation)
def test_mutated_robot_files(work, mutations, text_op):
    _robot(work, mutations, text_op)


@pytest.mark.slow
@_settings("robot", slow=True)
@given(mutations=st.lists(mutation, min_size=1, max_size=6), text_op=st.none() | text_mutation)
def test_mutated_robot_files_slow(work, mutations, text_op):
    _robot(work, mutations, text_op)


def _override_text(data: Any, choice: int, value: Any, raw: str | None) -> str:
    locs = [loc for loc in _paths(data) if loc]
    loc = locs[choice % len(locs)]
    key = ".".join(str(k) for k in loc)
    if raw is not None:
        return f"{key}={raw}"
    try:
        return f"{key}={_dump(value).strip()}" if not isinstance(value, str) else f"{key}={value}"
    except (TypeError, ValueError):
        return f"{key}="


override = st.tuples(st.integers(0, 10**6), values, st.none() | yaml_text | st.sampled_from(_NASTY_TEXT))


def _overrides(raw_overrides: list, garbage: list[str]) -> None:
    data = dict(_PROBLEM_DATA[0], robot=_ROBOT_DATA)  # paths into the robot file too (robot.links.0...)
    texts = [_override_text(data, *o) for o in raw_overrides] + garbage
    _expect_user_error_only(load_problem, PROBLEMS[0], texts)


@_settings("override")
@given(raw_overrides=st.lists(override, min_size=1, max_size=3),
       garbage=st.lists(st.one_of(yaml_text, st.sampled_from(["=", "a=", "=1", "..=1", "robot.=1", "robot=",
                                                               "robot.links.-1.mass_kg=1"])), max_size=1))
def test_random_overrides(raw_overrides, garbage):
    _overrides(raw_overrides, garbage)


@pytest.mark.slow
@_settings("override", slow=True)
@given(raw_overrides=st.lists(override, min_size=1, max_size=5), garbage=st.lists(yaml_text, max_size=2))
def test_random_overrides_slow(raw_overrides, garbage):
    _overrides(raw_overrides, garbage)


# --------------------------------------------------------------------------------------------
# gait CSV

_GAIT_ROWS = GAIT.read_text(encoding="utf-8").splitlines()
_CELL_TEXT = st.one_of(st.sampled_from(["", " ", "nan", "NaN", "inf", "-inf", "1e400", "1_0.5", "0x10", "١٢",
                                        "1,5", "\"1\"", "'1'", "1e-400", "-0", "+5", "5.", ".5", "1e5", "-1e5",
                                        "100", "100.0000001", "0", "-1", "\x00", "\ufeff0", "1 2"]),
                       st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=6))


def _gait_text(ops: list) -> bytes:
    rows = [r.split(",") for r in _GAIT_ROWS]
    for choice, op, cell in ops:
        r = choice % len(rows)
        c = (choice // len(rows)) % len(rows[r])
        if op == "cell":
            rows[r][c] = cell
        elif op == "drop_row" and len(rows) > 1:
            del rows[r]
        elif op == "double_row":
            rows.insert(r, list(rows[r]))
        elif op == "drop_column":
            for row in rows:
                if c < len(row):
                    del row[c]
        elif op == "keep_rows":
            rows = rows[: 1 + choice % len(rows)]
        elif op == "swap_rows" and len(rows) > 2:
            s = 1 + (choice // 7) % (len(rows) - 1)
            rows[r], rows[s] = rows[s], rows[r]
    return "\n".join(",".join(row) for row in rows).encode("utf-8", errors="surrogatepass")


gait_ops = st.lists(st.tuples(st.integers(0, 10**6),
                              st.sampled_from(["cell", "cell", "cell", "drop_row", "double_row", "drop_column",
                                               "keep_rows", "swap_rows"]), _CELL_TEXT), min_size=1, max_size=4)


def _gait(work: Path, ops: list, tail: bytes, running: bool) -> None:
    from biped_ocp.reference import load_gait_csv, running_reference

    path = _fresh(work, "gait.csv")
    path.write_bytes(_gait_text(ops) + tail)
    _expect_user_error_only(load_gait_csv, path)
    if running:
        _expect_user_error_only(running_reference, path)


@_settings("gait")
@given(ops=gait_ops, tail=st.sampled_from([b"", b"\n", b"\n\n", b"\xff\xfe", b"\x00", b",,,\n"]))
def test_mutated_gait_csv(work, ops, tail):
    _gait(work, ops, tail, running=False)


@_settings("running")
@given(ops=gait_ops)
def test_mutated_gait_csv_through_the_running_reference(work, ops):
    """What ``validate`` and ``run`` do with a gait file: load it and fit the running reference."""
    _gait(work, ops, b"", running=True)


@pytest.mark.slow
@_settings("gait", slow=True)
@given(ops=st.lists(gait_ops.flatmap(lambda x: st.just(x[0])), min_size=1, max_size=8),
       tail=st.binary(max_size=8))
def test_mutated_gait_csv_slow(work, ops, tail):
    _gait(work, ops, tail, running=True)


# --------------------------------------------------------------------------------------------
# catalog CSV rows

_N_ROWS = 6


def _head(name: str) -> list[list[str]]:
    return [r.split(",") for r in (CATALOG / name).read_text(encoding="utf-8").splitlines()[: _N_ROWS + 1]]


_MOTORS = _head("mgdb_maxon_motors.csv")
_GEARS = _head("mgdb_maxon_gearboxes.csv")


def _catalog_dir(work: Path, ops: list) -> Path:
    """A small catalog directory of the shipped layout whose MGDB rows are mutated by ``ops``."""
    tables = {"mgdb_maxon_motors.csv": [list(r) for r in _MOTORS],
              "mgdb_maxon_gearboxes.csv": [list(r) for r in _GEARS]}
    for choice, table, op, cell in ops:
        rows = tables[table]
        r = choice % len(rows)
        c = (choice // len(rows)) % len(rows[r])
        if op == "cell":
            rows[r][c] = cell
        elif op == "drop_cell":
            del rows[r][c]
        elif op == "double_row":
            rows.insert(r, list(rows[r]))
        elif op == "drop_row" and len(rows) > 1:
            del rows[r]
    folder = _fresh(work, "catalog")
    folder.mkdir()
    for name, rows in tables.items():
        (folder / name).write_bytes("\n".join(",".join(row) for row in rows).encode("utf-8", errors="surrogatepass"))
    motors = [row[0] for row in _MOTORS[1:]]
    gears = [row[0] for row in _GEARS[1:]]
    (folder / "mgdb_maxon_compat.csv").write_text("\n".join(f"{m},{','.join(gears[:3])}" for m in motors) + "\n")
    (folder / "maxon_catalog.yaml").write_text("description: fuzz\nmotors: []\ngearheads: []\n")
    (folder / "curated_compat.yaml").write_text("description: fuzz\ncompatibility: {}\n")
    return folder


def _catalog(work: Path, ops: list) -> None:
    from biped_ocp.catalog import load_catalog

    _expect_user_error_only(load_catalog, _catalog_dir(work, ops))


catalog_ops = st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(["mgdb_maxon_motors.csv",
                                                                          "mgdb_maxon_gearboxes.csv"]),
                                 st.sampled_from(["cell", "cell", "cell", "drop_cell", "double_row", "drop_row"]),
                                 _CELL_TEXT), min_size=1, max_size=4)


@_settings("catalog")
@given(ops=catalog_ops)
def test_mutated_catalog_rows(work, ops):
    _catalog(work, ops)


@pytest.mark.slow
@_settings("catalog", slow=True)
@given(ops=st.lists(catalog_ops.flatmap(lambda x: st.just(x[0])), min_size=1, max_size=8))
def test_mutated_catalog_rows_slow(work, ops):
    _catalog(work, ops)


def test_the_unmutated_inputs_load(work):
    """The bases of the mutations are valid, so a mutation is what makes an input bad."""
    from biped_ocp.catalog import load_catalog
    from biped_ocp.reference import load_gait_csv

    assert [load_problem(p).problem.name for p in PROBLEMS] == [p.stem for p in PROBLEMS]
    assert load_robot(ROBOT).total_mass_kg == pytest.approx(9.2)
    assert load_gait_csv(GAIT).pct.size == len(_GAIT_ROWS) - 1
    small = load_catalog(_catalog_dir(work, []))
    assert len(small.motors) == _N_ROWS and len(small.gearheads) == _N_ROWS


def test_gearhead_stages_inf_is_a_user_error(work):
    """Found by test_mutated_catalog_rows_slow: a 'stages' cell 'inf' raised OverflowError."""
    from biped_ocp.catalog import load_catalog

    folder = _catalog_dir(work, [])
    rows = (folder / "mgdb_maxon_gearboxes.csv").read_text().splitlines()
    header = rows[0].split(",")
    cells = rows[1].split(",")
    cells[header.index("stages")] = "inf"
    (folder / "mgdb_maxon_gearboxes.csv").write_text("\n".join([rows[0], ",".join(cells), *rows[2:]]) + "\n")
    with pytest.raises(UserError, match="stages"):
        load_catalog(folder)


def test_tiny_torque_constant_is_a_user_error(work):
    """Found by the catalog fuzz: k_t = 1e-170 made k_t * k_v underflow to 0 (ZeroDivisionError)."""
    from biped_ocp.catalog import load_catalog

    folder = _catalog_dir(work, [])
    rows = (folder / "mgdb_maxon_motors.csv").read_text().splitlines()
    header = rows[0].split(",")
    cells = rows[1].split(",")
    cells[header.index("k_t")] = "1e-170"
    (folder / "mgdb_maxon_motors.csv").write_text("\n".join([rows[0], ",".join(cells), *rows[2:]]) + "\n")
    try:  # the row is absurd but parseable: either refused as a user error, or loaded without the derived
        catalog = load_catalog(folder)  # fields that would need the division (never a traceback)
    except UserError as exc:
        assert "k_t" in str(exc) or "torque" in str(exc)
        return
    motor = catalog.motors[0]
    assert motor.torque_constant == 1e-170
    assert not math.isfinite(motor.mechanical_time_constant) or motor.mechanical_time_constant > 0
