"""Pinocchio's own reading of an imported URDF, to check the tool's reduction against.

The import (:mod:`biped_ocp.spec.urdf_reduce`) reduces the URDF in the spec layer, where file:line
errors are made; this module builds the same robot the way Pinocchio does it
(:func:`pinocchio.buildModelFromUrdf`, then :func:`pinocchio.buildReducedModel` with the declared
locks) and compares mass matrix, inverse dynamics and contact positions at random states.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from biped_ocp.model.robot import RobotModel
from biped_ocp.spec.urdf_reduce import base_link_of, links_below, lock_values
from biped_ocp.spec.urdf_schema import UrdfRobot
from biped_ocp.spec.urdf_xml import read_urdf


def pinocchio_reduced_model(path: str | Path, decl: UrdfRobot) -> pin.Model:
    """Pinocchio's model of a URDF with every joint but the declaration's kept ones locked.

    Joints locked by the declaration take its values (mimic joints their mimic values); the joints
    above the base link are held at their neutral value, so the base link is fixed at the root.

    Parameters
    ----------
    path : path
        The URDF file.
    decl : UrdfRobot
        The import declaration.

    Returns
    -------
    pinocchio.Model
        The reduced model (fixed base).
    """
    doc = read_urdf(Path(path))
    base = base_link_of(doc, decl)
    values, _, _ = lock_values(doc, decl, base, links_below(doc, base))
    model = pin.buildModelFromUrdf(str(path))
    q = pin.neutral(model)
    lock = []
    for jid in range(1, model.njoints):
        name = model.names[jid]
        if name in decl.joints:
            continue
        lock.append(jid)
        joint = model.joints[jid]
        value = values.get(name, 0.0)
        if joint.nq == 1:
            q[joint.idx_q] = value
        elif joint.nq == 2 and joint.nv == 1:  # continuous: (cos, sin)
            q[joint.idx_q:joint.idx_q + 2] = (np.cos(value), np.sin(value))
    return pin.buildReducedModel(model, lock, q)


def _q_ref(reference: pin.Model, names: tuple[str, ...], q: np.ndarray) -> np.ndarray:
    """Configuration of ``reference`` for joint angles ``q`` given by name."""
    out = pin.neutral(reference)
    for name, value in zip(names, q):
        joint = reference.joints[reference.getJointId(name)]
        if joint.nq == 1:
            out[joint.idx_q] = value
        else:
            out[joint.idx_q:joint.idx_q + 2] = (np.cos(value), np.sin(value))
    return out


def _v_index(reference: pin.Model, names: tuple[str, ...]) -> np.ndarray:
    return np.array([reference.joints[reference.getJointId(n)].idx_v for n in names], dtype=int)


@dataclass(frozen=True)
class Agreement:
    """Largest differences between the tool's model and Pinocchio's reduced URDF model.

    Attributes
    ----------
    mass_matrix : float
        max |M - M_ref| over the states [kg, kg m, kg m^2].
    rnea : float
        max |tau - tau_ref| [N m or N].
    contacts : float
        max |p - p_ref| over the contact points [m].
    states : int
        Number of random states compared.
    """

    mass_matrix: float
    rnea: float
    contacts: float
    states: int

    def worst(self) -> float:
        """The largest of the three differences."""
        return max(self.mass_matrix, self.rnea, self.contacts)


def compare_with_reference(robot: RobotModel, reference: pin.Model, contact_frames: dict[str, tuple[str, np.ndarray]],
                           states: int = 20, seed: int = 0) -> Agreement:
    """Compare a fixed-base robot model with a reference Pinocchio model of the same joints.

    Parameters
    ----------
    robot : RobotModel
        The tool's model, built without base axes.
    reference : pinocchio.Model
        E.g. :func:`pinocchio_reduced_model`; joints are matched by name.
    contact_frames : dict
        Contact point of ``robot`` -> (frame of ``reference``, point in that frame [m]).
    states : int
        Random states (q, v, a) drawn from a seeded generator.
    seed : int
        Seed of the generator.
    """
    if robot.n_base:
        raise ValueError("compare a model built without base axes")
    names = robot.joint_names
    vi = _v_index(reference, names)
    rng = np.random.default_rng(seed)
    data, ref_data = robot.model.createData(), reference.createData()
    worst = np.zeros(3)
    for _ in range(states):
        q, v, a = (rng.uniform(-np.pi, np.pi, robot.nq) for _ in range(3))
        qr = _q_ref(reference, names, q)
        vr, ar = np.zeros(reference.nv), np.zeros(reference.nv)
        vr[vi], ar[vi] = v, a
        m = pin.crba(robot.model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        mr = pin.crba(reference, ref_data, qr)
        mr = (np.triu(mr) + np.triu(mr, 1).T)[np.ix_(vi, vi)]
        tau = pin.rnea(robot.model, data, q, v, a)
        tau_ref = pin.rnea(reference, ref_data, qr, vr, ar)[vi]
        pin.framesForwardKinematics(robot.model, data, q)
        pin.framesForwardKinematics(reference, ref_data, qr)
        err_p = 0.0
        for name, (frame, point) in contact_frames.items():
            p = data.oMf[robot.model.getFrameId(name)].translation
            pr = ref_data.oMf[reference.getFrameId(frame)].act(np.asarray(point, dtype=float))
            err_p = max(err_p, float(np.max(np.abs(p - pr))))
        worst = np.maximum(worst, [np.max(np.abs(m - mr)), np.max(np.abs(tau - tau_ref)), err_p])
    return Agreement(mass_matrix=float(worst[0]), rnea=float(worst[1]), contacts=float(worst[2]), states=states)


def _reference_points(reference: pin.Model, path: Path, decl: UrdfRobot) -> dict[str, tuple[str, np.ndarray]]:
    """Contact point -> (frame of ``reference``, point in it [m]) as the declaration defines them."""
    doc = read_urdf(path)
    data = reference.createData()
    pin.framesForwardKinematics(reference, data, pin.neutral(reference))
    out = {}
    for c in decl.contacts:
        offset = np.asarray(c.offset_m, dtype=float)
        if c.frame is not None:
            out[c.name] = (c.frame, offset)
            continue
        sphere = doc.link(c.sphere).spheres[c.index]
        rot = data.oMf[reference.getFrameId(c.sphere)].rotation
        out[c.name] = (c.sphere, np.asarray(sphere.center) + rot.T @ np.array([0.0, 0.0, -sphere.radius]) + offset)
    return out


def pinocchio_agreement(robot: RobotModel, decl: UrdfRobot, path: str | Path, states: int = 20) -> Agreement:
    """How closely an imported robot matches Pinocchio's reduced model of its URDF (fixed base, random states).

    Parameters
    ----------
    robot : RobotModel
        The imported robot's model (its base axes are ignored: it is rebuilt on a fixed base).
    decl : UrdfRobot
        The import declaration.
    path : path
        The URDF file.
    states : int
        Seeded random states compared.
    """
    from biped_ocp.model.robot import build_robot_model

    fixed = build_robot_model(robot.description, ())
    reference = pinocchio_reduced_model(path, decl)
    return compare_with_reference(fixed, reference, _reference_points(reference, Path(path), decl), states=states)
