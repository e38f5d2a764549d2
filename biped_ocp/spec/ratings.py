"""Schema of the ratings a problem adds to its units' catalog data: ``actuators.ratings``.

Example (a 1000 uF bus capacitor on a driver rated for 50 V, springs that may deflect 25 deg)::

    actuators:
      ratings:
        bus_capacitance_f: 1.0e-3
        max_bus_voltage_v: 50.0
        max_spring_deflection_deg: 25.0

Every field is optional: a limit without its rating is reported as "not rated"
(:mod:`biped_ocp.limits`), never passed silently.
"""

from __future__ import annotations

from biped_ocp.spec.base import Frozen, PositiveFloat


class Ratings(Frozen):
    """Ratings of the units that the catalog does not hold.

    Attributes
    ----------
    bus_capacitance_f : float, optional
        Capacitance on the supply bus [F]; with it the bus voltage under regeneration is checked.
    max_bus_voltage_v : float, optional
        Highest bus voltage the drivers tolerate [V]; default the upper end of the driver model's
        supply range (``catalogs/maxon_drivers.yaml``).
    max_spring_deflection_deg : float, optional
        Largest spring deflection |theta* - q| the SEA allows [deg].
    """

    bus_capacitance_f: PositiveFloat | None = None
    max_bus_voltage_v: PositiveFloat | None = None
    max_spring_deflection_deg: PositiveFloat | None = None
