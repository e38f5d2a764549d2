"""Schema of the motor driver (servo controller) of the actuators: ``actuators.driver`` in a problem file.

Example (an ESCON 50/5 from ``catalogs/maxon_drivers.yaml`` on a 24 V bus, its datasheet output
voltage limit instead of the full supply)::

    actuators:
      supply_voltage_v: 24.0
      driver:
        model: ESCON 50/5          # fills the current limits from the drivers table
        pwm_headroom: datasheet    # 0.98 x 24 V at the motor; default 0: the full supply (the paper's model)

or with explicit figures (any driver)::

      driver: {peak_current_a: 15.0, continuous_current_a: 5.0}

Explicit figures win over the table's. The spec layer only checks the fields; the table is read
when the model or the screen is built (:func:`biped_ocp.catalog.drivers.resolve_driver`).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AllowInfNan, Field, Strict

from biped_ocp.spec.base import Frozen

#: A share of the supply voltage the output stage cannot apply (PWM duty-cycle limit), 0..0.5.
Headroom = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0.0, lt=0.5)]
#: Driver supply [V]: 1 V to 400 V, the range of ``actuators.supply_voltage_v`` (maxon drivers run
#: at 10-70 V; an industrial drive's DC link at 400 V).
_Volts = Annotated[float, Strict(), AllowInfNan(False), Field(ge=1.0, le=400.0)]
#: Driver current [A]: 10 mA (the smallest maxon motors draw tens of mA; less moves no leg) to
#: 1000 A (maxon's largest drivers give 50 A peak, industrial servo drives a few hundred).
_Amperes = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0.01, le=1000.0)]


class Driver(Frozen):
    """Motor driver of every joint (one driver per motor, all of the same type).

    Attributes
    ----------
    model : str, optional
        Key or order number of a driver in ``catalogs/maxon_drivers.yaml`` (e.g. ``ESCON 50/5``,
        ``409510``); its figures fill the fields not given here.
    supply_voltage_v : float, optional
        Supply (bus) voltage of the driver [V]; default ``actuators.supply_voltage_v``.
    peak_current_a : float, optional
        Peak output current limit [A] (the driver clips the motor current to it); default the
        table's figure, or no driver limit (the motor's stall current bounds the screen).
    continuous_current_a : float, optional
        Continuous output current rating [A], checked against the RMS current; default the
        table's figure, or unchecked.
    pwm_headroom : float or "datasheet"
        Share of the supply voltage the output stage cannot apply: the voltage limit at the motor is
        (1 - pwm_headroom) x supply. Default 0 (none), so that the paper's verdicts keep their
        meaning; ``datasheet``: 1 - the table's max. output voltage fraction (ESCON 0.02, EPOS4 0.1).
    """

    model: str | None = None
    supply_voltage_v: _Volts | None = None
    peak_current_a: _Amperes | None = None
    continuous_current_a: _Amperes | None = None
    pwm_headroom: Headroom | Literal["datasheet"] = 0.0
