#!/usr/bin/env python
"""Which demand source should the catalog screen use?  A measurement over the shipped problems.

For each shipped problem (hopping and running of BioBiped1) and at least 20 catalog units (the
best-ranked feasible units of a whole-catalog screen, a seeded random draw of other units, and the
paper's RE 30 + GP 32 C), the screen's predicted utilization of each limit is set against what
step 3 of the pipeline with that unit actually shows, run with the limits lifted (no voltage clip,
no current limit), so that clipped units still give a truth:

- peak voltage (utilization of the voltage limit: an error of 0.05 is 5 % of the supply),
- peak current, RMS motor torque (thermal), gearhead peak output torque,

each as screen - truth in units of the limit (positive: conservative, negative: optimistic), with
the truth computed by :func:`biped_ocp.sizing.confirm.step3_verdict` (the limits of
:mod:`biped_ocp.limits` on the simulated signals). Sources:

- ``stiff/ideal``: step 1's stiff robot (the paper's eqs. 4, 5, 1), perfect tracking (the screen
  before the controller-aware rows),
- ``stiff``: the same demand with the step-3 controller's rows (:mod:`biped_ocp.sizing.tracking`),
- ``elastic``: step 3 of the problem's own unit (the reference unit's spring torque and joint
  angle), with the controller's rows.

Every screen here runs without a voltage reserve; the reserve is then measured on the voltage
errors: the smallest fraction rho with (1 + rho) screen - step 3 >= -0.05 on every unit-joint of a
calibration set, calibrated on one shipped motion and validated on the other, and both ways. Units
"near feasibility" are those whose step-3 voltage utilization is at most 2 on every joint (beyond
that no reserve changes a verdict: the screen calls them infeasible too). Then the reserve's growth
beyond the supply over all units, with the default reserve applied: the smallest g with
u (1 + g max(0, u - 1)) - step 3 >= -0.05, u = (1 + reserve) screen, calibrated and validated the
same way (it changes no utilization <= 1, so no verdict).

The screen's voltage may be conservative, never optimistic by more than 5 % of the supply.

Usage::

    python -m benchmarks.study_demand_sources [--units 21] [--seed 2011] [--duration 1.5] [--csv out.csv]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import statistics
import time
from pathlib import Path

import numpy as np

from biped_ocp.catalog import load_catalog
from biped_ocp.metrics import joint_metrics
from biped_ocp.model.biped import build_biped
from biped_ocp.pipeline.run import run_pipeline
from biped_ocp.pipeline.steps import ControllerLimits
from biped_ocp.sizing import screen, summarize_units
from biped_ocp.sizing.confirm import step3_verdict
from biped_ocp.sizing.job import sizing_options, with_unit
from biped_ocp.sizing.options import VOLTAGE_RESERVE, VOLTAGE_RESERVE_GROWTH, voltage_utilization
from biped_ocp.sizing.sources import demands, motor_tracking
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ("biobiped1_hopping", "biobiped1_running")
CHECKS = ("supply_voltage", "peak_current", "rms_torque", "gearhead_peak_torque")
SOURCES = ("stiff/ideal", "stiff", "stiff+dev", "elastic")
#: Voltage errors below this (in units of the supply) count as optimistic beyond the bound.
BOUND = -0.05


def _units(loaded, biped, result, catalog, options, n_units: int, seed: int):
    """(motor key, gearhead key, n_p per group) of the units to study."""
    res = screen(demands(result, biped, "stiff"), catalog, loaded.problem.sizing.lever_ratios, options)
    units = summarize_units(res, "mass")
    best = [u for u in units if u.feasible][: n_units // 2]
    rng = np.random.default_rng(seed)
    rest = [u for u in units if u not in best]
    extra = [rest[i] for i in rng.choice(len(rest), size=min(len(rest), n_units - len(best) - 1), replace=False)]
    chosen = [(u.motor, u.gearhead, dict(u.n_p)) for u in best + extra]
    ref = catalog.reference_drive
    if ref is not None:
        n_p = {g: a.lever_ratio for g, a in loaded.problem.actuators.joints.items()}
        chosen.append((ref[0].key, ref[1].key, n_p))
    return chosen


def study(name: str, n_units: int, seed: int, duration: float | None) -> list[dict]:
    overrides = [f"pipeline.duration_s={duration}"] if duration else []
    loaded = load_problem(ROOT / "problems" / f"{name}.yaml", overrides)
    biped = build_biped(loaded.problem, loaded.base_dir)
    result = run_pipeline(loaded, biped)
    catalog = load_catalog()
    options = dataclasses.replace(sizing_options(loaded), voltage_reserve=0.0, voltage_reserve_growth=0.0)
    chosen = _units(loaded, biped, result, catalog, options, n_units, seed)
    tracking = motor_tracking(loaded.problem.pipeline)
    source_demands = {s: demands(result, biped, s.split("/")[0].split("+")[0],
                                 None if s.endswith("/ideal") else tracking, deviation=s.endswith("+dev"))
                      for s in SOURCES}
    rows = []
    for k, (motor, gearhead, n_p) in enumerate(chosen):
        t0 = time.perf_counter()
        candidate = with_unit(biped, catalog, motor, gearhead, n_p)
        truth = run_pipeline(loaded, candidate, limits=ControllerLimits(supply_voltage=math.inf))
        if truth.status != "ok":
            print(f"  [{k + 1}/{len(chosen)}] {motor} + {gearhead}: step 3 failed ({truth.metadata}); skipped")
            continue
        m, g = catalog.motor(motor), catalog.gearhead(gearhead)
        util_true = step3_verdict(loaded, truth, candidate, catalog, (m, g), n_p).utilization()
        track: dict[str, float] = {}
        for joint, group in zip(candidate.actuated, candidate.groups, strict=True):
            err = joint_metrics(truth, joint).max_abs_tracking_error_q_deg
            track[group] = max(track.get(group, 0.0), err)
        for source in SOURCES:
            res = screen(source_demands[source], catalog.subset([m]), {grp: [n_p[grp]] for grp in n_p}, options)
            for group in n_p:
                row = res.candidate(res.find(group, m.key, g.key, n_p[group]))
                for check in CHECKS:
                    pred, true = row.get(f"util_{check}"), util_true.get(group, {}).get(check)
                    if pred is None or true is None or not (math.isfinite(pred) and math.isfinite(true)):
                        continue
                    rows.append({"problem": name, "motor": motor, "gearhead": gearhead, "group": group,
                                 "n_p": n_p[group], "source": source, "check": check, "screen": pred, "step3": true,
                                 "error": pred - true, "step3_tracking_deg": track.get(group, math.nan)})
        print(f"  [{k + 1}/{len(chosen)}] {motor} + {gearhead} (n_p {n_p}): {time.perf_counter() - t0:.1f} s")
    return rows


def _table(rows: list[dict], title: str) -> None:
    print(f"\n{title}")
    print(f"{'source':12s} {'check':22s} {'n':>4s} {'median':>8s} {'mean':>8s} {'rms':>7s} {'most optim.':>12s} "
          f"{'most cons.':>11s} {'< -0.05':>8s}")
    for source in SOURCES:
        for check in CHECKS:
            e = [r["error"] for r in rows if r["source"] == source and r["check"] == check]
            if not e:
                continue
            print(f"{source:12s} {check:22s} {len(e):4d} {statistics.median(e):8.3f} {statistics.fmean(e):8.3f} "
                  f"{math.sqrt(statistics.fmean([x * x for x in e])):7.3f} {min(e):12.3f} {max(e):11.3f} "
                  f"{sum(x < BOUND for x in e):8d}")


def near_feasibility(rows: list[dict]) -> list[dict]:
    """Rows of units whose step-3 voltage utilization is at most 2 on every joint."""
    worst: dict[tuple, float] = {}
    for r in rows:
        if r["check"] == "supply_voltage":
            key = (r["problem"], r["motor"], r["gearhead"])
            worst[key] = max(worst.get(key, 0.0), r["step3"])
    return [r for r in rows if worst.get((r["problem"], r["motor"], r["gearhead"]), math.inf) <= 2.0]


def reserve_needed(rows: list[dict]) -> float:
    """Smallest rho >= 0 with (1 + rho) screen - step 3 >= BOUND on every voltage row."""
    need = [(r["step3"] + BOUND - r["screen"]) / r["screen"] for r in rows if r["screen"] > 0]
    return max([0.0, *need])


def with_growth(rows: list[dict], rho: float, growth: float = 0.0) -> list[float]:
    """Voltage errors with the reserve rho and its growth beyond the supply (none by default)."""
    return [float(voltage_utilization(r["screen"], 1.0, rho, growth)) - r["step3"] for r in rows]


def growth_needed(rows: list[dict], rho: float) -> float:
    """Smallest growth g >= 0 with u (1 + g max(0, u - 1)) - step 3 >= BOUND on every voltage row
    (inf when a row below the supply is optimistic beyond the bound: no growth reaches it)."""
    need = 0.0
    for r in rows:
        u = voltage_utilization(r["screen"], 1.0, rho, 0.0)
        if r["step3"] + BOUND > u:
            need = max(need, math.inf if u <= 1.0 else ((r["step3"] + BOUND) / u - 1.0) / (u - 1.0))
    return need


def summarize(rows: list[dict]) -> None:
    _table(rows, "all units: screen - step 3 (lifted limits), in units of each limit; + conservative, - optimistic")
    near = near_feasibility(rows)
    _table(near, "units near feasibility (step-3 voltage utilization <= 2 on every joint):")
    print("\nvoltage reserve rho (fraction of the predicted peak), near-feasible unit-joints, calibrate -> validate:")
    for source in SOURCES:
        volt = [r for r in near if r["source"] == source and r["check"] == "supply_voltage"]
        for cal, val in ((PROBLEMS[0], PROBLEMS[1]), (PROBLEMS[1], PROBLEMS[0])):
            rho = reserve_needed([r for r in volt if r["problem"] == cal])
            e = with_growth([r for r in volt if r["problem"] == val], rho)
            e_cal = with_growth([r for r in volt if r["problem"] == cal], rho)
            print(f"  {source:12s} rho {rho:.3f} from {cal}: on {val} median {statistics.median(e):+.3f} worst "
                  f"{min(e):+.3f}, {sum(x < BOUND for x in e)} of {len(e)} beyond -0.05 (on {cal}: median "
                  f"{statistics.median(e_cal):+.3f})")
        rho = reserve_needed(volt)
        e = with_growth(volt, rho)
        print(f"  {source:12s} rho {rho:.3f} from both: median {statistics.median(e):+.3f}, most conservative "
              f"{max(e):+.3f}")
    print(f"\ngrowth of the default reserve ({VOLTAGE_RESERVE:g}) beyond the supply, all unit-joints, "
          f"calibrate -> validate (default growth {VOLTAGE_RESERVE_GROWTH:g}):")
    for source in SOURCES:
        volt = [r for r in rows if r["source"] == source and r["check"] == "supply_voltage"]
        for cal, val in ((PROBLEMS[0], PROBLEMS[1]), (PROBLEMS[1], PROBLEMS[0])):
            g = growth_needed([r for r in volt if r["problem"] == cal], VOLTAGE_RESERVE)
            if math.isinf(g):
                print(f"  {source:12s} no growth from {cal}: a unit-joint at or below the supply is optimistic beyond "
                      "-0.05 there")
                continue
            e = with_growth([r for r in volt if r["problem"] == val], VOLTAGE_RESERVE, g)
            print(f"  {source:12s} growth {g:.4f} from {cal}: on {val} {sum(x < BOUND for x in e)} of {len(e)} beyond "
                  f"-0.05, worst {min(e):+.3f}")
        e = with_growth(volt, VOLTAGE_RESERVE, VOLTAGE_RESERVE_GROWTH)
        bad = [x for x in e if x < BOUND]
        print(f"  {source:12s} with the defaults: {len(bad)} of {len(e)} beyond -0.05, worst {min(e):+.3f}, most "
              f"conservative {max(e):+.3f}")
    print("\nwithout reserve:")
    for source in SOURCES:
        v = [r for r in rows if r["source"] == source and r["check"] == "supply_voltage"]
        bad = sorted((r for r in v if r["error"] < BOUND), key=lambda r: r["error"])
        print(f"{source}: voltage optimistic by more than 5 % of the supply on {len(bad)} of {len(v)} unit-joints"
              + (f" (worst {bad[0]['error']:.3f}: {bad[0]['problem']} {bad[0]['motor']} {bad[0]['group']})" if bad
                 else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--units", type=int, default=21)
    ap.add_argument("--seed", type=int, default=2011)
    ap.add_argument("--duration", type=float, default=None, help="simulated time [s] (default the problem's)")
    ap.add_argument("--csv", type=Path, default=None)
    args = ap.parse_args()
    rows = []
    for name in PROBLEMS:
        print(f"== {name}")
        rows += study(name, args.units, args.seed, args.duration)
    summarize(rows)
    if args.csv:
        with open(args.csv, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()
