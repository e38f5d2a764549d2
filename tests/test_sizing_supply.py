"""Supply-side figures (biped_ocp.sizing.supply): closed forms.

* sinusoidal power P = U0 I0 sin(2 pi t), one period: E+ = E- = U0 I0 / pi; the trapezoid rule on
  200 001 samples (the kinks at t = 0, 1/2, 1 are samples) is exact to O(h^2) ~ 1e-10 relative;
* two motors with opposite power: the net supply current is zero, each motor alone has its energy;
* constant returned power P for T seconds into a capacitor C at V_s: E = P T,
  V = sqrt(V_s^2 + 2 P T / C) (energy balance, exact up to round-off: 1e-12).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_ocp.sizing import SizingError
from biped_ocp.sizing.supply import absorbed_energy, bus_currents, bus_voltage_peak, supply_figures


def test_sinusoid_positive_and_regenerated_energy() -> None:
    t = np.linspace(0.0, 1.0, 200_001)
    u0, i0 = 12.0, 2.0
    f = supply_figures(t, np.full((t.size, 1), u0), i0 * np.sin(2 * np.pi * t)[:, None], 24.0, capacitance=None)
    expected = u0 * i0 / math.pi
    for name, value in (("positive", f.positive_energy), ("regenerated", f.regenerated_energy)):
        assert value == pytest.approx(expected, rel=1e-9), f"{name} energy {value} vs {expected}"
    assert f.net_energy == pytest.approx(0.0, abs=1e-9)
    assert f.peak_supply_current == pytest.approx(u0 * i0 / 24.0, rel=1e-9)
    assert f.peak_regenerated_current == pytest.approx(u0 * i0 / 24.0, rel=1e-9)
    assert math.isnan(f.bus_voltage_peak)


def test_motors_share_the_bus() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    power = 5.0 * np.ones_like(t)
    u = np.column_stack([np.full_like(t, 10.0), np.full_like(t, 10.0)])
    i = np.column_stack([power / 10.0, -power / 10.0])  # one motor drives, the other brakes as hard
    f = supply_figures(t, u, i, 24.0, joints=("hip", "knee"))
    assert (f.peak_supply_current, f.peak_regenerated_current, f.positive_energy, f.regenerated_energy) == (0, 0, 0, 0)
    assert f.positive_energy_per_motor == pytest.approx((5.0, 0.0), abs=1e-12)
    assert f.regenerated_energy_per_motor == pytest.approx((0.0, 5.0), abs=1e-12)
    assert f.bus_voltage_rise == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(bus_currents(u, i, 24.0), u * i / 24.0, rtol=0, atol=0)


def test_capacitor_takes_up_returned_energy() -> None:
    t = np.linspace(0.0, 0.3, 3001)
    p_back, duration, cap, vs = 40.0, 0.1, 2.2e-3, 24.0
    power = np.where(t < 0.1, 20.0, np.where(t < 0.2, -p_back, 20.0))  # drive, brake for 0.1 s, drive
    t_edges = np.array([0.0, 0.1 - 1e-12, 0.1, 0.2 - 1e-12, 0.2, 0.3])  # piecewise constant, exact edges
    p_edges = np.array([20.0, 20.0, -p_back, -p_back, 20.0, 20.0])
    e = absorbed_energy(t_edges, p_edges)
    assert e == pytest.approx(p_back * duration, rel=1e-9), e
    assert bus_voltage_peak(vs, e, cap) == pytest.approx(math.sqrt(vs**2 + 2 * e / cap), rel=1e-12)
    assert bus_voltage_peak(vs, e, cap) == pytest.approx(math.sqrt(vs**2 + 2 * p_back * duration / cap), rel=1e-9)
    f = supply_figures(t, np.full((t.size, 1), 10.0), (power / 10.0)[:, None], vs, capacitance=cap)
    # sampled at 0.1 ms, the edges cost at most one step of returned power: 40 W x 1e-4 s
    assert f.absorbed_energy == pytest.approx(p_back * duration, abs=p_back * 1e-4)
    assert f.bus_voltage_peak > vs and f.regenerated_energy == pytest.approx(p_back * duration, abs=p_back * 1e-4)


def test_errors() -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(SizingError, match="supply voltage"):
        supply_figures(t, np.ones((11, 1)), np.ones((11, 1)), 0.0)
    with pytest.raises(SizingError, match="do not match"):
        supply_figures(t, np.ones((11, 2)), np.ones((11, 1)), 24.0)
    with pytest.raises(SizingError, match="capacitance"):
        bus_voltage_peak(24.0, 1.0, 0.0)
