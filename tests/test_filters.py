"""biped_ocp.filters gives scipy.signal's numbers bit for bit (the hopping OCP starts from them).

Equality is exact (``np.array_equal``), not within a tolerance: the module exists to avoid importing
scipy.signal (about 1 s) without moving any result of the pipeline, the sizing or the OCP.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from biped_ocp import filters
from biped_ocp.pipeline.steps import filtered_derivatives

RNG = np.random.default_rng(20261223)
CUTOFFS = [0.003, 0.02, 0.05, 0.08, 0.1, 0.2, 0.5, 0.9, 0.98, *RNG.uniform(0.001, 0.99, 12)]


@pytest.mark.parametrize("order", range(1, 9))
def test_butterworth_design_is_scipys(order):
    for wn in CUTOFFS:
        b, a = filters.butter_lowpass(order, wn)
        b_ref, a_ref = signal.butter(order, wn)
        assert np.array_equal(b, b_ref) and np.array_equal(a, a_ref), (order, wn)
    # in Hz with a sampling rate, as the sizing demands call it (40 Hz at 1 ms, 5 Hz at 0.5 ms)
    for cutoff, fs in ((40.0, 1000.0), (5.0, 2000.0), (12.5, 500.0)):
        b, a = filters.butter_lowpass(order, cutoff, fs=fs)
        b_ref, a_ref = signal.butter(order, cutoff, fs=fs)
        assert np.array_equal(b, b_ref) and np.array_equal(a, a_ref), (order, cutoff, fs)


@pytest.mark.parametrize("order", [1, 2, 4, 6])
def test_filtfilt_is_scipys(order):
    for wn in CUTOFFS[:9]:
        b, a = signal.butter(order, wn)
        x = RNG.standard_normal((400, 3)).cumsum(axis=0)
        for padlen in (None, 0, 3 * (order + 1), 399):
            got = filters.filtfilt(b, a, x, axis=0, padlen=padlen)
            want = signal.filtfilt(b, a, x, axis=0, padtype="odd", padlen=padlen)
            assert np.array_equal(got, want), (order, wn, padlen)
        assert np.array_equal(filters.filtfilt(b, a, x[:, 1]), signal.filtfilt(b, a, x[:, 1], padtype="odd"))
        assert np.array_equal(filters.filtfilt(b, a, x.T, axis=1), signal.filtfilt(b, a, x.T, axis=1, padtype="odd"))


def test_lfilter_and_its_state_are_scipys():
    x = RNG.standard_normal(700)
    # the sizing's first-order spring filter with an initial state
    a1 = 0.93
    got, zf = filters.lfilter([(1.0 - a1) / 3.0], [1.0, -a1], x, zi=np.array([a1 * x[0] / 3.0]))
    want, zf_ref = signal.lfilter([(1.0 - a1) / 3.0], [1.0, -a1], x, zi=[a1 * x[0] / 3.0])
    assert np.array_equal(got, want) and np.array_equal(zf, zf_ref)
    # a general filter without state, a[0] != 1 (normalized), numerator shorter than denominator
    b, a = [0.2, 0.5], [2.0, -0.7, 0.1, 0.05]
    assert np.array_equal(filters.lfilter(b, a, x), signal.lfilter(b, a, x))
    assert np.array_equal(filters.lfilter([0.5], [2.0], x), signal.lfilter([0.5], [2.0], x))
    assert np.array_equal(filters.lfilter_zi(b, a), signal.lfilter_zi(b, a))


def test_pipeline_derivatives_are_those_of_scipy():
    dt, n = 1e-3, 1501
    t = np.arange(n) * dt
    x = np.column_stack([np.sin(2 * np.pi * 2 * t), np.abs(np.sin(2 * np.pi * 3.1 * t)), RNG.standard_normal(n)])
    first, second = filtered_derivatives(x, dt, 40.0)
    b, a = signal.butter(4, 40.0 / (0.5 / dt))
    smooth = signal.filtfilt(b, a, x, axis=0, padtype="odd", padlen=15)
    want = np.gradient(smooth, dt, axis=0, edge_order=2)
    assert np.array_equal(first, want)
    assert np.array_equal(second, np.gradient(want, dt, axis=0, edge_order=2))


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="0 < wn < 1"):
        filters.butter_lowpass(4, 1.0)
    with pytest.raises(ValueError, match="positive integer"):
        filters.butter_lowpass(0, 0.1)
    with pytest.raises(ValueError, match="greater than padlen"):
        filters.filtfilt(*signal.butter(4, 0.1), np.ones(10))
    with pytest.raises(ValueError, match="a\\[0\\]"):
        filters.lfilter([1.0], [0.0, 1.0], np.ones(5))


def test_many_filters_at_once_are_scipys():
    x = RNG.standard_normal(600).cumsum()
    b = RNG.standard_normal((7, 3))
    b[:, 0] = 0.0  # as the motor loop's numerators
    a = np.column_stack([np.ones(7), RNG.uniform(-1.8, -1.2, 7), RNG.uniform(0.4, 0.8, 7)])
    got = filters.lfilter_many(b, a, x)
    assert got.shape == (7, 600)
    for i in range(7):
        assert np.array_equal(got[i], signal.lfilter(b[i], a[i], x)), i
    xs = RNG.standard_normal((7, 600))
    got = filters.lfilter_many(b[:, :2], 2.0 * a, xs)
    for i in range(7):
        assert np.array_equal(got[i], signal.lfilter(b[i, :2], 2.0 * a[i], xs[i])), i
