"""Regenerate what the guides in docs/ show: each worked example's output and each file-format reference.

    python docs/build.py                 # run every example, rewrite the generated blocks of the guides
    python docs/build.py --check         # exit 1 when a block is stale (the tests run this, per block)
    python docs/build.py --only size     # one example (or reference) by name

A guide marks what this script writes:

* ``<!-- example: NAME -->`` ... ``<!-- /example -->``: the command of :data:`EXAMPLES` ``NAME`` and
  what it printed on stdout (progress goes to stderr and is not shown). A regenerated output is
  the same when its text is, its numbers agree within one unit of their last printed digit or
  0.2 % (whichever is larger), and wall times are ignored.
* ``<!-- reference: NAME -->`` ... ``<!-- /reference -->``: a table of every field of a file format,
  from the shipped JSON Schema (``schemas/*.schema.json``, written by ``biped-ocp schema``); it
  must be exactly as regenerated.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


@dataclass(frozen=True)
class Example:
    """A command of a guide: its arguments (paths relative to the repository) and the guide showing it."""

    guide: str
    args: tuple[str, ...]


EXAMPLES = {
    "size": Example("sizing.md", ("size", "problems/biobiped1_hopping.yaml", "pipeline.duration_s=0.32",
                                  "sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0]", "sizing.confirm=1",
                                  "sizing.shortlist=1", "--out", "report")),
    "size_ocp": Example("sizing.md", ("size", "problems/biobiped1_hopping_sizing.yaml", "--ocp", "pipeline.duration_s=0.7",
                                      "report.animation=false", "sizing.motor_families=[RE]",
                                      "sizing.lever_ratios=[3.0, 4.0]", "sizing.confirm=1", "sizing.shortlist=1",
                                      "sizing.ocp.units=2", "ocp.mesh.intervals=12", "ocp.continuation=[]",
                                      "ocp.settle_cycles=1", "contact.smoothing_m=3.0e-3",
                                      "contact.friction_velocity_m_per_s=0.3", "ocp.resimulation.velocity_tolerance=1.0",
                                      "ocp.resimulation.current_tolerance=1.0", "--out", "report")),
    "compare": Example("compare.md", ("compare", "problems/biobiped1_hopping.yaml", "310007+166940",
                                      "148867+223089@hip=3,knee=3,ankle=3", "pipeline.duration_s=0.32",
                                      "--out", "report")),
    "batch": Example("batch.md", ("batch", "docs/examples/hip_and_supply.yaml", "--workers", "1",
                                  "--out", "report")),
    "codesign": Example("codesign.md", ("optimize", "problems/ocp_codesign_hopping.yaml", "ocp.mesh.intervals=8",
                                        "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
                                        "ocp.resimulation.closed_loop_cycles=0", "contact.smoothing_m=3.0e-3",
                                        "contact.friction_velocity_m_per_s=0.3", "ocp.resimulation.velocity_tolerance=1.0",
                                        "ocp.resimulation.current_tolerance=1.0", "--out", "report")),
    "pareto_run": Example("pareto.md", ("pareto", "problems/pareto_hopping.yaml", "pipeline.duration_s=0.7",
                                    "ocp.mesh.intervals=16", "ocp.settle_cycles=1", "ocp.continuation=[]",
                                    "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
                                    "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
                                    "ocp.resimulation.rating_tolerance=100", "sizing.motor_families=[RE]",
                                    "sizing.lever_ratios=[3.0, 4.0]", "pareto.points=3",
                                    "pareto.screen_margin=1.0", "--out", "report")),
    "optimize": Example("optimize.md", ("optimize", "problems/ocp_min_voltage_hopping.yaml", "ocp.mesh.intervals=16",
                                        "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
                                        "ocp.elastic.enabled=false", "ocp.starts.from_store=false",
                                        "ocp.resimulation.velocity_tolerance=1.0",
                                        "ocp.resimulation.rating_tolerance=100", "--out", "report")),
}

#: name -> (guide, schema file, the object whose fields are listed ("" the whole file), path prefix)
REFERENCES = {
    "problem": ("problem.md", "problem.schema.json", "", ""),
    "robot": ("problem.md", "robot.schema.json", "", "robot."),
    "sizing": ("sizing.md", "problem.schema.json", "Sizing", "sizing."),
    "sizing_ocp": ("sizing.md", "problem.schema.json", "SizingOcp", "sizing.ocp."),
    "sweep": ("batch.md", "sweep.schema.json", "", ""),
    "ocp": ("optimize.md", "problem.schema.json", "Ocp", "ocp."),
    "pareto": ("pareto.md", "problem.schema.json", "Pareto", "pareto."),
}

_NUMBER = re.compile(r"[-+]?(?:\d[\d,]*\.?\d*|\.\d+)(?:e[-+]?\d+)?")
_TIMES = re.compile(r"[-+]?\d+(?:\.\d+)? (?=s\b|jobs/min)")


# ------------------------------------------------------------------------------------------ examples


def run_example(name: str) -> str:
    """Run example ``name`` in a scratch folder; the block it gives (the command, then its stdout)."""
    ex = EXAMPLES[name]
    args = [str(ROOT / a) if (ROOT / a).is_file() else a for a in ex.args]
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    with tempfile.TemporaryDirectory() as tmp:
        env["BIPED_OCP_OPTIMA"] = os.path.join(tmp, "optima")  # an empty store of optima: no extra start
        proc = subprocess.run([sys.executable, "-m", "biped_ocp", *args], capture_output=True, text=True, cwd=tmp,
                              env=env, timeout=900, stdin=subprocess.DEVNULL)
    if proc.returncode not in (0, 1, 3):
        raise RuntimeError(f"example {name}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    shown = " ".join(a if "=" not in a or a.startswith("-") else _quote(a) for a in ex.args)
    return f"```console\n$ biped-ocp {shown}\n{proc.stdout.rstrip()}\n```\n(exit {proc.returncode})"


def _quote(arg: str) -> str:
    return f'"{arg}"' if any(c in arg for c in "[]{}* ") else arg


def _numbers(text: str) -> tuple[list[str], list[str]]:
    masked = _TIMES.sub("<t> ", text)
    return _NUMBER.split(masked), _NUMBER.findall(masked)


def _close(expected: str, actual: str) -> bool:
    a, b = float(expected.replace(",", "")), float(actual.replace(",", ""))
    digits = expected.split("e")[0]
    last = 10.0 ** -(len(digits.split(".")[1]) if "." in digits else 0)
    if "e" in expected:
        last *= 10.0 ** int(expected.split("e")[1])
    return abs(a - b) <= max(last, 2e-3 * abs(a)) * (1 + 1e-9)


def same_output(expected: str, actual: str) -> list[str]:
    """Where ``actual`` departs from ``expected`` (empty: the same within the tolerances of the module docstring)."""
    words_e, nums_e = _numbers(expected)
    words_a, nums_a = _numbers(actual)
    if words_e != words_a:
        diff = next((f"{x!r} -> {y!r}" for x, y in zip(words_e, words_a) if x != y), "a different number of lines")
        return [f"text differs: {diff}"]
    return [f"{x} -> {y}" for x, y in zip(nums_e, nums_a) if not _close(x, y)]


# ------------------------------------------------------------------------------------------ references


def _type(spec: dict) -> str:
    if "$ref" in spec:
        return spec["$ref"].rsplit("/", 1)[1]
    if "enum" in spec:
        return " / ".join(f"`{v}`" for v in spec["enum"])
    if "const" in spec:
        return f"`{spec['const']}`"
    if "anyOf" in spec or "oneOf" in spec:
        return " or ".join(_type(s) for s in spec.get("anyOf", spec.get("oneOf")) if s.get("type") != "null")
    if spec.get("type") == "array":
        return f"list of {_type(spec.get('items', {}))}"
    return {"number": "number", "integer": "integer", "string": "string", "boolean": "true / false",
            "object": "mapping"}.get(spec.get("type", ""), spec.get("type", "any"))


def _range(spec: dict) -> str:
    members = [s for s in spec.get("anyOf", []) if s.get("type") != "null"]
    if len(members) == 1:  # an optional field: its bounds are its one non-null member's
        spec = {**members[0], **spec}
    parts = []
    for key, word in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<"),
                      ("minItems", "items >="), ("maxItems", "items <=")):
        if key in spec:
            parts.append(f"{word} {spec[key]:g}" if isinstance(spec[key], (int, float)) else f"{word} {spec[key]}")
    return ", ".join(parts)


def _describe(spec: dict) -> str:
    text = spec.get("description", "")
    text = re.sub(r"^\([^)]*\)\s*", "", text)  # the numpydoc type, already in the type column
    return text.replace("|", "\\|").replace("\n", " ")


def _refs(spec: object, listed: str = "") -> list[tuple[str, str]]:
    """Every ``$ref`` inside a field's schema, with how its path goes on: ``""`` (the field itself),
    ``"[]"`` (a list's entries) or ``".<name>"`` (a mapping's values)."""
    if isinstance(spec, list):
        return [r for s in spec for r in _refs(s, listed)]
    if not isinstance(spec, dict):
        return []
    if "$ref" in spec:
        return [(spec["$ref"], listed)]
    found = []
    for key, value in spec.items():
        if key in ("anyOf", "oneOf", "allOf"):
            found += _refs(value, listed)
        elif key == "items":
            found += _refs(value, "[]")
        elif key == "additionalProperties":
            found += _refs(value, ".<name>")
    return list(dict.fromkeys(found))


def _rows(schema: dict, model: dict, prefix: str, seen: tuple[str, ...] = ()) -> list[str]:
    rows, nested = [], []
    for field, spec in model.get("properties", {}).items():
        default = spec.get("default")
        shown = "" if default is None or isinstance(default, (dict, list)) and len(json.dumps(default)) > 40 \
            else f"`{json.dumps(default)}`"
        rows.append(f"| `{prefix}{field}` | {_type(spec)} | {shown} | {_range(spec)} | {_describe(spec)} |")
        nested += [(field, ref.rsplit("/", 1)[1], listed) for ref, listed in _refs(spec)]
    for field, name, listed in nested:
        if name in seen:
            continue
        sub = schema["$defs"][name]
        kind = sub.get("properties", {}).get("kind", {}).get("const")
        where = f"{prefix}{field}[kind={kind}]." if listed == "[]" and kind else f"{prefix}{field}{listed}."
        rows += _rows(schema, sub, where, (*seen, name))
    return rows


def reference(name: str) -> str:
    """The reference table of ``name`` (:data:`REFERENCES`), from the shipped JSON Schema."""
    _, file, model, prefix = REFERENCES[name]
    schema = json.loads((ROOT / "schemas" / file).read_text(encoding="utf-8"))
    root = schema["$defs"][model] if model else schema
    head = ["| field | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    note = (f"Generated from `schemas/{file}` by `python docs/build.py`; cross-field checks are "
            "`biped-ocp validate`'s.")
    return "\n".join([note, "", *head, *_rows(schema, root, prefix)])


# ------------------------------------------------------------------------------------------ the guides


def _block(kind: str, name: str) -> re.Pattern:
    return re.compile(rf"(<!-- {kind}: {re.escape(name)} -->)(.*?)(<!-- /{kind} -->)", re.S)


def current(kind: str, name: str) -> str:
    """The block ``name`` as the guide has it now."""
    guide = (EXAMPLES[name].guide if kind == "example" else REFERENCES[name][0])
    found = _block(kind, name).search((DOCS / guide).read_text(encoding="utf-8"))
    if found is None:
        raise LookupError(f"docs/{guide} has no <!-- {kind}: {name} --> block")
    return found.group(2).strip("\n")


def write(kind: str, name: str, text: str) -> None:
    """Replace the block ``name`` of its guide with ``text``."""
    guide = DOCS / (EXAMPLES[name].guide if kind == "example" else REFERENCES[name][0])
    page = guide.read_text(encoding="utf-8")
    new, count = _block(kind, name).subn(lambda m: f"{m.group(1)}\n{text}\n{m.group(3)}", page)
    if count != 1:
        raise LookupError(f"{guide}: expected one <!-- {kind}: {name} --> block, found {count}")
    guide.write_text(new, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Regenerate (or with ``--check`` compare) the chosen blocks; exit 1 when a check finds a stale one."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare, write nothing; exit 1 when stale")
    ap.add_argument("--only", help=f"comma-separated names of {', '.join([*EXAMPLES, *REFERENCES])}")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.only.split(",")] if args.only else [*REFERENCES, *EXAMPLES]
    stale = 0
    for name in names:
        kind = "reference" if name in REFERENCES else "example"
        text = reference(name) if kind == "reference" else run_example(name)
        if args.check:
            problems = (same_output(current(kind, name), text) if kind == "example" else
                        ([] if current(kind, name) == text else ["differs from the schema"]))
            stale += bool(problems)
            print(f"{kind} {name}: " + ("current" if not problems else "STALE: " + "; ".join(problems[:5])))
        else:
            write(kind, name, text)
            print(f"{kind} {name}: written")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
