"""An optimum as full-robot trajectories and figures: the collocation points, the nodes, the metrics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from biped_ocp.ocp.nlp import SolveResult
from biped_ocp.ocp.outcome import OcpMetrics, WorkSmoothing
from biped_ocp.ocp.periodic import SMOOTHED_WORK, PeriodicOcp
from biped_ocp.ocp.running import RunningOcp
from biped_ocp.results import Trajectory

#: Total vertical GRF below this share of the weight counts as "in the air" [1].
AIR_GRF_SHARE = 1e-3


def stage_peaks(ocp: PeriodicOcp, res: SolveResult) -> dict:
    """Peak |U| per joint of the OCP's own (reduced) controls [V]."""
    u = np.asarray(res.values.get("u", np.zeros((0, 0))))
    return {j: float(np.max(np.abs(u[i]))) for i, j in enumerate(ocp.view.joint_names)} if u.size else {}


def extract(ocp: PeriodicOcp, res: SolveResult, p_value: np.ndarray) -> tuple[Trajectory, Trajectory, OcpMetrics]:
    """Full-robot trajectories at the points and the nodes, and the figures, of a solution of ``ocp``
    at plant parameters ``p_value``."""
    view, plant, biped, scheme = ocp.view, ocp.plant, ocp.biped, ocp.scheme
    vals = ocp.evaluator()(res.w, p_value)
    names = view.outputs.name_out()
    node_t, node_x, u_t, u, pt_t, pt_x = (np.asarray(v.full()) for v in vals[:6])
    energies = {k: float(v) for k, v in zip(ocp.cost_exprs, vals[6 + len(names):])}
    smoothed = energies.pop(SMOOTHED_WORK, None)
    node_t, u_t, pt_t = node_t.ravel(), u_t.ravel(), pt_t.ravel()
    xf_nodes = view.full_states(node_x).T
    xf_pts = view.full_states(pt_x).T
    uf = view.full_controls(u).T
    u_pts = scheme.point_controls(uf, ocp.disc.points.interval)
    if isinstance(ocp, RunningOcp):  # the full cycle from the half (legs swapped)
        node_t, xf_nodes, uf, pt_t, xf_pts, u_pts = ocp.unroll(node_t, xf_nodes, uf, pt_t, xf_pts, u_pts, u_t)
    points = _point_signals(ocp, pt_t, xf_pts, u_pts, p_value)
    nodes = Trajectory(node_t, {"x": xf_nodes, "u": scheme.node_controls(uf)}, {"x": plant.x.labels, "u": biped.actuated})
    metrics = _metrics(ocp, res, points, nodes, uf, energies)
    if smoothed is not None:
        width = float(ocp.spec.objective.work_smoothing_w)
        bound = width * math.log(2.0) * len(ocp.biped.actuated) * metrics.cycle_time_s
        metrics = dataclasses.replace(metrics, work_smoothing=WorkSmoothing(width, smoothed, energies["positive_work"],
                                                                            bound))
    if ocp.flight:
        n_f = ocp.n_flight
        mid_out = view.outputs(node_x[:, n_f // 2], u[:, 0], p_value)
        lowest = mid_out[list(names).index("contact_positions")].full().ravel()[2::3]
        metrics = dataclasses.replace(metrics, clearance_mid_flight_m=float(lowest.min()))
    return points, nodes, metrics


def _point_signals(ocp: PeriodicOcp, pt_t: np.ndarray, xf_pts: np.ndarray, u_pts: np.ndarray,
                   p_value: np.ndarray) -> Trajectory:
    """The full plant's signals at the points (both legs) from the expanded states and voltages."""
    plant, biped = ocp.plant, ocp.biped
    full = plant.outputs.map(len(pt_t))(xf_pts.T, u_pts.T, p_value)
    fo = {n: np.asarray(v.full()).T for n, v in zip(plant.outputs.name_out(), full)}
    lay, act = plant.x, biped.actuated
    sig = {"q": xf_pts[:, lay["q"]], "v": xf_pts[:, lay["v"]], "theta": xf_pts[:, lay["theta"]],
           "dtheta": xf_pts[:, lay["dtheta"]], "voltage": fo["voltage"], "current": fo["current"],
           "motor_speed": fo["motor_speed"], "joint_motor_torque": fo["joint_motor_torque"],
           "spring_torque": fo["spring_torque"], "electrical_power": fo["electrical_power"],
           "grf_z": fo["grf"][:, 2::3], "grf_x": fo["grf"][:, 0::3], "contact_z": fo["contact_positions"][:, 2::3]}
    coords = biped.robot.coordinate_names
    cols = {"q": coords, "v": coords, "grf_z": biped.feet, "grf_x": biped.feet, "contact_z": biped.robot.contact_frames}
    cols.update({k: act for k in ("theta", "dtheta", "voltage", "current", "motor_speed", "joint_motor_torque",
                                  "spring_torque", "electrical_power")})
    return Trajectory(pt_t, sig, cols)


def _metrics(ocp: PeriodicOcp, res: SolveResult, points: Trajectory, nodes: Trajectory, uf: np.ndarray,
             energies: dict) -> OcpMetrics:
    biped, act = ocp.biped, ocp.biped.actuated
    coords = biped.robot.coordinate_names
    grf_tot = points["grf_z"].sum(axis=1)
    air = grf_tot < AIR_GRF_SHARE * biped.weight
    wts = np.diff(np.concatenate([[0.0], points.time]))  # the points' spacing: the flight time's resolution
    gait, base_range = None, (float(np.ptp(points["q"][:, coords.index("base_z")])) if "base_z" in coords else None)
    if isinstance(ocp, RunningOcp):
        gait, base_range = ocp.gait_metrics(points, nodes)
    return OcpMetrics(
        cycle_time_s=float(nodes.time[-1]), flight_time_s=float(np.sum(wts[air])),
        flight_phase_s=float(nodes.time[ocp.n_flight]) if ocp.flight else 0.0,
        peak_voltage_v={j: float(np.max(np.abs(uf[:, i]))) for i, j in enumerate(act)},
        peak_current_a={j: float(np.max(np.abs(points["current"][:, i]))) for i, j in enumerate(act)},
        peak_grf_bw=float(grf_tot.max() / biped.weight), energy_j=energies, objective=res.objective,
        min_contact_height_in_flight_m=float(points["contact_z"][air].min()) if air.any() else None,
        max_lowest_contact_height_m=float(points["contact_z"].min(axis=1).max()),
        base_height_range_m=base_range, gait=gait)

