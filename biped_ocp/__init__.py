"""biped_ocp: optimal-control trajectory and actuator sizing for elastic legged robots.

Data flows one way: YAML problem -> validated spec (:mod:`biped_ocp.spec`) -> model
(:mod:`biped_ocp.model`: robot, actuators, contact) -> pipeline / OCP -> results -> report.
SI units everywhere inside the package; non-SI units only at the YAML boundary via suffixed keys.
"""

__version__ = "0.1.0"
