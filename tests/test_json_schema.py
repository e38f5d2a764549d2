"""The JSON Schemas of problem, robot and sweep files: current, valid, and accepting every shipped file."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator

from biped_ocp.cli.main import main
from biped_ocp.spec import base, problem, robot_schema, sweep, urdf_schema
from biped_ocp.spec.json_schema import KINDS, SHORTHANDS, json_schema, schema_text
from biped_ocp.spec.yaml_io import _plain, _read_yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = ROOT / "schemas"
#: kind -> the shipped files of that kind
SHIPPED = {
    "problem": sorted((ROOT / "problems").glob("*.yaml")),
    "robot": sorted((ROOT / "problems" / "robots").glob("*.yaml")),
    "sweep": sorted((ROOT / "problems" / "sweeps").glob("*.yaml")),
}
FILES = [(kind, path) for kind, paths in SHIPPED.items() for path in paths]


@pytest.fixture(scope="module")
def validators() -> dict[str, Draft202012Validator]:
    return {kind: Draft202012Validator(json_schema(kind)) for kind in KINDS}


def _data(path: Path) -> object:
    """A YAML file as the loader reads it: plain dicts, lists and scalars."""
    return _plain(_read_yaml(path))


def _errors(validator: Draft202012Validator, data: object) -> list[str]:
    return [f"{'.'.join(map(str, e.absolute_path))}: {e.message}" for e in validator.iter_errors(data)]


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_shipped_schema_is_what_the_command_writes(kind, tmp_path, capsys):
    out = tmp_path / f"{kind}.schema.json"
    with pytest.raises(SystemExit) as exc:
        main(["schema", kind, "--out", str(out)])
    assert exc.value.code == 0, capsys.readouterr().err
    shipped = (SCHEMAS / f"{kind}.schema.json").read_text(encoding="utf-8")
    assert out.read_text(encoding="utf-8") == shipped == schema_text(kind), \
        f"schemas/{kind}.schema.json is stale: biped-ocp schema {kind} --out schemas/{kind}.schema.json"


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_schema_is_valid_draft_2020_12(kind):
    schema = json.loads((SCHEMAS / f"{kind}.schema.json").read_text(encoding="utf-8"))
    Draft202012Validator.check_schema(schema)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert "biped-ocp validate" in schema["description"]


def test_every_kind_has_shipped_files():
    assert all(SHIPPED.values()), SHIPPED


@pytest.mark.parametrize(("kind", "path"), FILES, ids=[f"{k}:{p.name}" for k, p in FILES])
def test_shipped_file_matches_its_schema(kind, path, validators):
    assert _errors(validators[kind], _data(path)) == []


@pytest.mark.parametrize(("kind", "path"), FILES, ids=[f"{k}:{p.name}" for k, p in FILES])
def test_shipped_file_names_its_schema_on_its_first_line(kind, path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    prefix = "# yaml-language-server: $schema="
    assert first.startswith(prefix), first
    assert (path.parent / first[len(prefix):]).resolve() == (SCHEMAS / f"{kind}.schema.json").resolve(), first


def test_descriptions_and_ranges_come_from_the_models(validators):
    schema = json_schema("problem")
    knee = schema["$defs"]["JointActuator"]["properties"]["stiffness_nm_per_rad"]
    assert "N m/rad" in knee["description"] and knee["minimum"] > 0 and "maximum" in knee
    assert schema["$defs"]["Pipeline"]["properties"]["duration_s"]["maximum"] == 60.0


def _bad_problems() -> dict[str, tuple[dict, str]]:
    """Name -> (a shipped problem broken in one way, a word of the schema's complaint)."""
    good = _data(ROOT / "problems" / "biobiped1_hopping.yaml")
    cases = {}

    def case(name: str, word: str):
        data = copy.deepcopy(good)
        cases[name] = (data, word)
        return data

    case("unknown top-level key", "pipelin")["pipelin"] = {}
    case("unknown nested key", "stifness_nm_per_rad")["actuators"]["joints"]["knee"]["stifness_nm_per_rad"] = 1.0
    case("wrong type", "not of type 'number'")["pipeline"]["duration_s"] = "fast"
    case("boolean for a number", "not of type 'number'")["actuators"]["supply_voltage_v"] = True
    case("out of range", "maximum")["pipeline"]["duration_s"] = 100.0
    case("negative stiffness", "minimum")["actuators"]["joints"]["knee"]["stiffness_nm_per_rad"] = -5.0
    case("unknown reference kind", "kind")["reference"]["kind"] = "skipping"
    del case("missing required section", "actuators")["actuators"]
    case("a URDF file as the robot file", "robot")["robot"] = "robots/bolt/bolt.URDF"
    return cases


@pytest.mark.parametrize("name", sorted(_bad_problems()))
def test_bad_problem_is_rejected(name, validators):
    data, word = _bad_problems()[name]
    errors = _errors(validators["problem"], data)
    assert errors and any(word in e for e in errors), errors


def test_bad_robot_and_sweep_are_rejected(validators):
    robot = _data(ROOT / "problems" / "robots" / "biobiped1.yaml")
    no_kind = copy.deepcopy(robot)
    no_kind["links"][0]["shape"].pop("kind")
    assert _errors(validators["robot"], no_kind)
    negative_mass = copy.deepcopy(robot)
    negative_mass["links"][0]["mass_kg"] = -1.0
    assert _errors(validators["robot"], negative_mass)
    sweep_data = _data(ROOT / "problems" / "sweeps" / "hopping_units_pipeline.yaml")
    no_axis_kind = copy.deepcopy(sweep_data)
    no_axis_kind["axes"][0].pop("kind")
    assert _errors(validators["sweep"], no_axis_kind)
    bad_record = copy.deepcopy(sweep_data)
    bad_record["record"] = ["jionts"]
    assert _errors(validators["sweep"], bad_record)
    no_equals = copy.deepcopy(sweep_data)
    no_equals["overrides"] = ["pipeline.duration_s 0.64"]
    assert _errors(validators["sweep"], no_equals)


@pytest.mark.parametrize(("text", "ok"), [("pipeline.duration_s=0.64", True), ("description=a: b", True),
                                          ("robot.links.0.mass_kg=", True), ("pipeline.duration_s", False),
                                          ("=1", False), ("pipeline..duration_s=1", False), (" .x=1", False)])
def test_override_pattern_is_the_loaders(text, ok, validators):
    from biped_ocp.errors import SpecError
    from biped_ocp.spec.overrides import parse_override

    try:
        parse_override(text)
        parsed = True
    except SpecError:
        parsed = False
    assert parsed == ok
    assert (_errors(validators["sweep"], {"base": "p.yaml", "overrides": [text]}) == []) == ok


def test_member_without_kind_is_refused_by_the_model_too():
    """A tagged union reads ``kind`` before defaults apply: the schema requires it as the model does."""
    from pydantic import ValidationError

    robot = _data(ROOT / "problems" / "robots" / "biobiped1.yaml")
    robot_schema.RobotDescription.model_validate(robot)
    robot["links"][0]["shape"].pop("kind")
    with pytest.raises(ValidationError):
        robot_schema.RobotDescription.model_validate(robot)


def test_shorthands_are_accepted_by_schema_and_model(validators):
    data = _data(ROOT / "problems" / "biobiped1_hopping_catalog.yaml")
    data["actuators"]["joints"]["hip"]["motor"] = 310007
    assert _errors(validators["problem"], data) == []
    assert problem.JointActuator.model_validate(data["actuators"]["joints"]["hip"]).motor == "310007"
    axis = {"kind": "values", "field": "pipeline.duration_s", "values": [1.0]}
    assert _errors(validators["sweep"], {"base": "p.yaml", "axes": [axis]}) == []
    assert sweep.ValuesAxis.model_validate(axis).field == ["pipeline.duration_s"]


def _models() -> list[type]:
    """Every schema model of the spec layer."""
    seen, todo = [], [base.Frozen]
    while todo:
        cls = todo.pop()
        seen.append(cls)
        todo.extend(cls.__subclasses__())
    return seen


def test_every_before_validator_has_its_shorthand_in_the_schema():
    assert problem and urdf_schema  # imported: their models are subclasses of Frozen
    names = set().union(*(json_schema(k)["$defs"] for k in KINDS)) | {"Problem", "Sweep"}
    missing = []
    for cls in _models():
        if cls.__name__ not in names:
            continue
        decorators = cls.__pydantic_decorators__
        for dec in decorators.model_validators.values():
            if dec.info.mode != "after":
                missing.append(f"{cls.__name__}: a model_validator(mode={dec.info.mode!r})")
        for dec in decorators.field_validators.values():
            if dec.info.mode in ("before", "wrap", "plain"):
                missing.extend(f"{cls.__name__}.{f}" for f in dec.info.fields if (cls.__name__, f) not in SHORTHANDS)
    assert missing == [], f"add the shorthands these parse to SHORTHANDS in biped_ocp/spec/json_schema.py: {missing}"


@pytest.mark.parametrize(("kind", "name", "old", "new"), [
    ("problem", "biobiped1_hopping.yaml", "  duration_s: 1.5\n", "  duration_s: -1.5\n"),
    ("robot", "robots/biobiped1.yaml", "    mass_kg: 4.7\n", "    mass_kg: -4.7\n"),
    ("sweep", "sweeps/hopping_units_pipeline.yaml", "  kind: pipeline\n", "  kind: pipelin\n"),
])
def test_loader_errors_in_shipped_files_name_the_line_below_the_header(tmp_path, kind, name, old, new):
    """The header line is a comment: the loader skips it and counts it in its file:line messages."""
    from biped_ocp.errors import SpecError
    from biped_ocp.spec.loader import load_problem, load_robot
    from biped_ocp.spec.sweep import load_sweep

    source = ROOT / "problems" / name
    text = source.read_text(encoding="utf-8")
    assert text.count(old) == 1
    line = text[:text.index(old)].count("\n") + 1
    text = text.replace("robot: robots/", f"robot: {ROOT / 'problems' / 'robots'}/")  # same line count
    text = text.replace("base: ../", f"base: {ROOT / 'problems'}/")
    path = tmp_path / source.name
    path.write_text(text.replace(old, new), encoding="utf-8")
    load = {"problem": load_problem, "robot": load_robot, "sweep": load_sweep}[kind]
    with pytest.raises(SpecError) as exc:
        load(path)
    assert f"{path}:{line}:" in str(exc.value), (line, str(exc.value))
