"""The units' ratings on the OCP: the same limits as the verdict of a simulated trajectory.

References: the limits' own numeric definitions (biped_ocp.limits) evaluated on the NLP's point values;
tolerances 1e-9 relative (the same formulas, rounding only)."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from biped_ocp import api
from biped_ocp.limits import LIMITS, thermal
from biped_ocp.ocp.continuation import TRANSCRIBED
from biped_ocp.ocp.ratings import largest_mean_square_current
from biped_ocp.pipeline.run import build_reference

CATALOG_UNITS = [f"actuators.joints.{j}={{motor: '310007', gearhead: '166940', lever_ratio: 3.0, "
                 f"stiffness_nm_per_rad: {k}, damping_nm_s_per_rad: 0.05}}"
                 for j, k in (("hip", 260.0), ("knee", 100.0), ("ankle", 290.0))]


@pytest.fixture(scope="module")
def rated_ocp():
    loaded = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=6", "ocp.continuation=[]", *CATALOG_UNITS])
    biped = api.model(loaded)
    ocp, _ = TRANSCRIBED.get(loaded, biped, build_reference(loaded, biped), 6, "mirror")
    return ocp


def _values(ocp, seed: int = 7):
    """Every group's value and the point values at a perturbed guess."""
    nlp = ocp.nlp
    rng = np.random.default_rng(seed)
    w = nlp._stack("guess") / nlp._stack("scale") + 0.05 * rng.standard_normal(nlp._stack("scale").size)
    p = nlp.parameter_values
    groups = {g.name: np.asarray(ca.DM(nlp.function(f"g_{g.name}", [g.expr])(w, p)).full()) for g in nlp._groups}
    names = ("current", "motor_speed", "spring_torque")
    pts = nlp.function("pts", [ocp.outs[n] for n in names] + [ocp.disc.points.w, ocp.period])(w, p)
    vals = {n: np.asarray(ca.DM(v).full()) for n, v in zip((*names, "w", "period"), pts)}
    return groups, vals


def test_every_rated_limit_of_the_catalog_unit_is_imposed(rated_ocp):
    """RE 30 310007 + GP 32 C 166940 rate supply voltage (with the winding's thermal data), stall current,
    RMS torque, winding temperature, motor and gearhead input speed, gearhead peak and RMS torque; the
    driver and the spring deflection are not rated (no driver, no actuators.ratings): not imposed, said."""
    names = {g.name for g in rated_ocp.nlp._groups}
    rated = {"supply_voltage", "peak_current", "rms_torque", "winding_temperature", "motor_speed",
             "gearhead_input_speed", "gearhead_peak_torque", "gearhead_rms_torque"}
    assert rated <= names, names
    assert not {"driver_peak_current", "driver_continuous_current", "spring_deflection"} & names
    imposed = rated_ocp.limits.imposed
    assert imposed["knee: gearhead_peak_torque"].startswith("7.5 N m (catalog GP32C_166940.max_intermittent_torque")
    assert imposed["knee: spring_deflection"].startswith("not rated"), imposed["knee: spring_deflection"]


def test_the_groups_are_the_limits_definitions(rated_ocp):
    """At a perturbed point: the gearhead peak group is the spring torque bounded by n_p x the rating (the
    definition's signal tau_s / n_p <= rating), the RMS groups int x^2 - (r / c)^2 T with c from the
    definition (signal c x), the winding group int i^2 - m_max T."""
    ocp = rated_ocp
    groups, v = _values(ocp)
    r = ocp.ratings.joints["knee"]
    k = list(ocp.view.joint_names).index("knee_r")
    np.testing.assert_allclose(groups["gearhead_peak_torque"][k], v["spring_torque"][k], rtol=1e-12)
    gear = next(g for g in ocp.nlp._groups if g.name == "gearhead_peak_torque")
    np.testing.assert_allclose(gear.ub[k], r.n_p * r["gearhead_peak_torque"].value, rtol=1e-12)
    integral = float(np.sum(v["w"] * v["current"][k] ** 2))
    period = float(v["period"].ravel()[0])
    kt, nominal = r.torque_constant, r["rms_torque"].value
    assert groups["rms_torque"][k, 0] == pytest.approx(integral - (nominal / kt) ** 2 * period, rel=1e-9)
    m_max = largest_mean_square_current(r, ocp.spec.cycle.longest)
    assert groups["winding_temperature"][k, 0] == pytest.approx(integral - m_max * period, rel=1e-9)
    assert LIMITS["gearhead_peak_torque"].signal({"spring_torque": 2.0}, None, r) == pytest.approx(2.0 / r.n_p)


def test_largest_mean_square_current_inverts_the_steady_state_formula(rated_ocp):
    """The winding's rating as a mean square current: at m_max the periodic steady-state peak rise of
    limits.thermal equals the rating (1e-9 K), below it is lower."""
    r = rated_ocp.ratings.joints["hip"]
    t = r.thermal
    for cycle in (0.3, 0.6):
        m = largest_mean_square_current(r, cycle)
        rise = thermal.peak_winding_temperature(m, t.resistance_25, t.rth1, t.rth2, t.tau_w, t.ambient_c, cycle)
        assert rise - t.ambient_c == pytest.approx(r["winding_temperature"].value, abs=1e-9)
        lower = thermal.peak_winding_temperature(0.9 * m, t.resistance_25, t.rth1, t.rth2, t.tau_w, t.ambient_c, cycle)
        assert lower - t.ambient_c < r["winding_temperature"].value
    assert math.isfinite(m) and m > 0


def test_a_limit_switched_off_is_not_imposed_and_said():
    loaded = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=6", "ocp.continuation=[]", *CATALOG_UNITS,
                                                   "ocp.constraints.ratings.not_imposed=[gearhead_rms_torque]"])
    biped = api.model(loaded)
    ocp, _ = TRANSCRIBED.get(loaded, biped, build_reference(loaded, biped), 6, "mirror")
    assert "gearhead_rms_torque" not in {g.name for g in ocp.nlp._groups}
    assert ocp.limits.imposed["hip: gearhead_rms_torque"] == "not imposed: ocp.constraints.ratings.not_imposed"
    off = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=6", "ocp.continuation=[]", *CATALOG_UNITS,
                                                "ocp.constraints.ratings.enabled=false"])
    ocp, _ = TRANSCRIBED.get(off, api.model(off), build_reference(off, api.model(off)), 6, "mirror")
    assert not ocp.rating_groups
    assert ocp.limits.imposed["knee: gearhead_peak_torque"] == "not imposed: ocp.constraints.ratings.enabled is false"
    # the supply voltage's hard form is still the voltage group's: said, as not in full
    assert ocp.limits.imposed["knee: supply_voltage"] == (
        "not imposed in full: |U| <= 24 V (actuators.supply_voltage_v, the voltage group), the hot winding's "
        "resistance not (ocp.constraints.ratings.enabled is false)")


@pytest.fixture(scope="module")
def judged_optimum():
    """The minimum-voltage problem on 8 intervals with the catalog units (their inductance neglected, the
    closed loop off; the re-simulation's velocity and current tolerances lifted: 8 intervals resolve the
    angles only), solved and judged."""
    from biped_ocp.ocp.run import solve_ocp

    loaded = api.load("tests/data/ocp_band_hopping.yaml", [
        "ocp.mesh.intervals=8", "ocp.continuation=[]", "ocp.settle_cycles=1",
        "pipeline.duration_s=0.7", "ocp.resimulation.closed_loop_cycles=0", "ocp.elastic.enabled=false",
        "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
        *CATALOG_UNITS, "actuators.inductance=neglected"])
    return solve_ocp(loaded)


def test_an_optimum_is_judged_by_the_one_verdict_on_its_re_simulation(judged_optimum):
    """A solved optimum gets the design verdict of biped_ocp.limits on its open-loop re-simulation: the
    gearhead peak torque row is max |tau_s| / n_p along the simulated cycle (the plant's spring torque at
    the re-simulation's output steps, computed here again), the rating the catalog's."""
    out = judged_optimum
    assert out.success and out.resimulation is not None and out.design is not None, out.failure_paragraph()
    rs, plant = out.resimulation, TRANSCRIBED.values()[0].plant
    outs = plant.outputs.map(len(rs.fine_time))(rs.fine_states.T, rs.fine_voltage.T, plant.p_value())
    tau = np.asarray(outs[plant.outputs.name_out().index("spring_torque")].full()).T
    knee = [k for k, j in enumerate(plant.biped.actuated) if j.startswith("knee")]
    row = out.design.row("knee", "gearhead_peak_torque")
    assert row.demand == pytest.approx(np.max(np.abs(tau[:, knee])) / 3.0, rel=1e-9)
    assert row.rating == 7.5 and row.source.startswith("catalog GP32C_166940")
    assert out.design.status in ("feasible", "infeasible", "not rated") and out.design_line().startswith(
        "design verdict on the re-simulated cycle: ")


def test_an_imposed_rating_the_re_simulation_exceeds_makes_the_optimum_implausible(judged_optimum):
    """A limit the OCP held at its collocation points that the open-loop re-simulation exceeds by more than
    the allowance between the points is a disagreement of optimum and simulation: verdict implausible, the
    paragraph names the limit and the figure. Within the allowance, or a limit the OCP did not impose: the
    optimum stands (the design verdict says what it says)."""
    out = judged_optimum
    assert out.success and out.resimulation.within_tolerance, out.failure_paragraph()
    assert out.verdict == "implausible" and out.unresolved_ratings(), "8 intervals resolve no rating"
    row = out.design.row("knee", "gearhead_peak_torque")
    assert not out.limits.imposed["knee: gearhead_peak_torque"].startswith("not")

    def judged(utilization: float, name: str = "gearhead_peak_torque"):
        """The optimum with every row at most 0.9 of its rating but ``row``, renamed ``name``, at ``utilization``."""
        rows = tuple(dataclasses.replace(r, name=name, utilization=utilization) if r is row else
                     dataclasses.replace(r, utilization=min(r.utilization, 0.9)) for r in out.design.limits)
        return dataclasses.replace(out, design=dataclasses.replace(out.design, limits=rows))

    bad = judged(1.05)
    assert bad.verdict == "implausible" and bad.unresolved_ratings()
    text = bad.implausible_paragraph()
    assert "knee gearhead_peak_torque 1.050" in text and "2 %" in text, text
    assert judged(1.015).verdict == "ok"
    assert out.limits.imposed["knee: driver_peak_current"].startswith("not rated")
    assert judged(1.05, "driver_peak_current").verdict == "ok"


def test_another_units_ratings_equal_a_fresh_build_for_it(rated_ocp):
    """The unit is a parameter: the OCP built for RE 30 + GP 32 C 66:1 given RE 40 148867 + GP 42 C 12:1
    203115 at n_p 4 (plant parameters and set_ratings) has every rating group's value and bounds of an
    OCP built for that unit (reference: the fresh build; 1e-9 relative), without rebuilding."""
    from biped_ocp.limits.problem import problem_catalog, problem_ratings
    from biped_ocp.ocp.periodic import PeriodicOcp

    other = [f"actuators.joints.{j}={{motor: '148867', gearhead: '203115', lever_ratio: 4.0, "
             f"stiffness_nm_per_rad: {k}, damping_nm_s_per_rad: 0.05}}"
             for j, k in (("hip", 260.0), ("knee", 100.0), ("ankle", 290.0))]
    loaded = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=6", "ocp.continuation=[]", *other])
    biped = api.model(loaded)
    fresh = PeriodicOcp(
        biped, loaded.problem.ocp, build_reference(loaded, biped),
        problem_ratings(loaded, biped, problem_catalog(loaded)))
    ocp = rated_ocp
    saved = (ocp.ratings, ocp.nlp.parameter_value("p"))
    try:
        ocp.set_ratings(fresh.ratings)
        ocp.set_stage(None, fresh.plant.p_value())
        fresh.set_stage(None, fresh.plant.p_value())
        mine, _ = _values(ocp)
        theirs, _ = _values(fresh)
        for g in ocp.rating_groups:
            np.testing.assert_allclose(mine[g.name], theirs[g.name], rtol=1e-9, atol=1e-12, err_msg=g.name)
            mg = next(x for x in ocp.nlp._groups if x.name == g.name)
            fg = next(x for x in fresh.nlp._groups if x.name == g.name)
            np.testing.assert_allclose(mg.lb, fg.lb, rtol=1e-12, err_msg=g.name)
            np.testing.assert_allclose(mg.ub, fg.ub, rtol=1e-12, err_msg=g.name)
        assert ocp.limits.imposed["knee: gearhead_peak_torque"].startswith("11.3 N m"), ocp.limits.imposed
    finally:
        ocp.set_ratings(saved[0])
        ocp.nlp.set_parameter("p", saved[1])


def test_a_reused_nlp_gives_another_unit_the_optimum_of_a_fresh_build():
    """The transcription store keys by the NLP's structure, not the unit's numbers (on a robot without actuator
    mounts, where a unit's mass changes no link): solving unit B on the NLP built for unit A (plant parameters
    and ratings through use_unit) gives B's optimum of a fresh build, to the last digit (the group scales do
    not depend on the unit; reference: the fresh build's solve)."""
    from biped_ocp.ocp.run import solve_ocp

    def units(motor: str, gear: str, n_p: float) -> list[str]:
        return [f"actuators.joints.{j}={{motor: '{motor}', gearhead: '{gear}', lever_ratio: {n_p}, "
                f"stiffness_nm_per_rad: {k}, damping_nm_s_per_rad: 0.05}}"
                for j, k in (("hip", 260.0), ("knee", 100.0), ("ankle", 290.0))]

    toy = ["ocp.mesh.intervals=8", "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
           "ocp.resimulation.closed_loop_cycles=0", "ocp.elastic.enabled=false", "actuators.inductance=neglected",
           "ocp.starts.from_store=false"]
    def unmounted(loaded):  # a robot without actuator mounts: the units' masses would give B its own NLP
        robot = loaded.problem.robot
        joints = [j.model_copy(update={"actuator_mount": None}) for j in robot.joints]
        robot = robot.model_copy(update={"joints": joints, "included_actuator_mass_kg": {}})
        return dataclasses.replace(loaded, problem=loaded.problem.model_copy(update={"robot": robot}))

    a = unmounted(api.load("tests/data/ocp_band_hopping.yaml", [*toy, *units("310007", "166940", 3.0)]))
    b = unmounted(api.load("tests/data/ocp_band_hopping.yaml", [*toy, *units("148867", "203115", 4.0)]))
    TRANSCRIBED.clear()
    fresh = solve_ocp(b, resim=False)
    solve_ocp(a, resim=False)
    assert len(TRANSCRIBED.values()) == 1  # one NLP: A's solve reused B's
    reused = solve_ocp(b, resim=False)
    assert fresh.solve.status == reused.solve.status and fresh.solve.iterations == reused.solve.iterations
    assert reused.solve.objective == fresh.solve.objective, (reused.solve.objective, fresh.solve.objective)
    assert reused.limits.imposed["knee: gearhead_peak_torque"].startswith("11.3 N m")


def test_a_stage_without_the_ratings_is_an_nlp_without_them_and_the_final_has_them():
    """``ocp.continuation[].ratings: false``: the stage's NLP (the store of transcribed problems) has no
    rating group and says so in its setting; the final solve's problem, on the same mesh, has every rating
    group of the problem, and the two are different NLPs (the solution passes as a primal start)."""
    from biped_ocp.ocp.continuation import TranscribedProblems, stage_setting
    from biped_ocp.spec.ocp import ContinuationStage

    loaded = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=6", "ocp.continuation=[]", *CATALOG_UNITS])
    biped = api.model(loaded)
    ref = build_reference(loaded, biped)
    store = TranscribedProblems()
    lifted, built = store.get(loaded, biped, ref, 6, "mirror", rated=False)
    final, _ = store.get(loaded, biped, ref, 6, "mirror")
    assert built and lifted is not final and store.get(loaded, biped, ref, 6, "mirror", rated=False) == (lifted, False)
    assert not lifted.rating_groups and lifted.ratings_lifted
    assert {g.name for g in final.rating_groups} >= {"gearhead_peak_torque", "winding_temperature"}
    assert not final.ratings_lifted
    pv = lifted.set_stage(None)
    assert "without the ratings" in stage_setting(lifted, pv).text()
    assert stage_setting(lifted, pv).efficiency_switch_w == 0.5
    assert [b.name for b in lifted.nlp._blocks] == [b.name for b in final.nlp._blocks]
    wide = final.set_stage(ContinuationStage(efficiency_switch_w=20.0))  # a stage's efficiency switch [W]
    assert stage_setting(final, wide).efficiency_switch_w == 20.0 and "efficiency switch 20 W" in stage_setting(
        final, wide).text()
    assert stage_setting(final, final.set_stage(None)).efficiency_switch_w == 0.5


def test_the_judged_samples_hold_each_intervals_voltage_to_its_end(judged_optimum):
    """The re-simulation's output samples run from each interval's start to its end with the interval's
    voltage (every inner boundary twice), so that the verdict's trapezoidal integrals do not smear a
    signal's jump at a voltage step (the current, the inductance neglected) across the boundary: the
    trapezoidal integral of U^2 over the samples is the exact sum of U_k^2 h_k (1e-12). Measured on the
    catalog minimum-voltage optimum at 160 intervals (0.5 W efficiency switch): the old samples (one per
    boundary, with the next interval's voltage) put its hip RMS torque at 1.101 of the rating the OCP
    held at its points, these at 1.036."""
    from biped_ocp.limits import ops

    rs = judged_optimum.resimulation
    n = len(rs.time) - 1
    t = rs.fine_time.reshape(n, -1)
    np.testing.assert_array_equal(t[:, 0], rs.time[:-1])
    np.testing.assert_array_equal(t[:, -1], rs.time[1:])
    u = rs.fine_voltage.reshape(n, t.shape[1], -1)
    assert (u == u[:, :1]).all() and not np.allclose(u[1:, 0], u[:-1, -1])
    exact = np.sum(u[:, 0] ** 2 * np.diff(rs.time)[:, None], axis=0)
    sampled = ops.trapezoid_weights(rs.fine_time) @ rs.fine_voltage**2
    np.testing.assert_allclose(sampled, exact, rtol=1e-12)
