"""Butterworth low-pass design and zero-phase filtering, the same numbers as ``scipy.signal``.

``import scipy.signal`` costs about one second (scipy 1.17 parses the docstrings of every function
it wraps for array-API backends), which was 8 % of ``biped-ocp size`` and of every ``run``: the
pipeline and the sizing demands only need a Butterworth low-pass, ``filtfilt`` with odd padding and
a first-order ``lfilter``. They are written here with scipy's order of floating-point operations,
so the results are bit-identical to scipy's (tested against scipy.signal 1.17 in
tests/test_filters.py; the chaotic hopping OCP starts from these signals, and a last-bit change
would move it to another local optimum):

* :func:`butter_lowpass`: ``scipy.signal.butter(order, wn)`` (analog prototype poles, frequency
  pre-warping with fs = 2, bilinear transform, ``poly`` by successive convolutions);
* :func:`lfilter`: direct form II transposed, scipy's C loop (``y = z0 + b0 x``,
  ``z_i = (z_{i+1} + x b_{i+1}) - y a_{i+1}``, ``z_last = x b_last - y a_last``);
* :func:`lfilter_zi` and :func:`filtfilt` (``padtype="odd"``, ``method="pad"``).

Bottom layer: imports only numpy.
"""

from __future__ import annotations

import numpy as np


def butter_lowpass(order: int, wn: float, fs: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Digital Butterworth low-pass (b, a) of ``order`` at ``wn``.

    ``wn`` is the cut-off as a fraction of the Nyquist frequency (0 < wn < 1), or in Hz when the
    sampling rate ``fs`` [Hz] is given. Same as ``scipy.signal.butter(order, wn, fs=fs)``, bit for bit.
    """
    if int(order) != order or order < 1:
        raise ValueError(f"Butterworth order must be a positive integer, got {order!r}")
    wn_arr = np.asarray(wn, dtype=np.float64)
    if fs is not None:
        wn_arr = wn_arr / (float(fs) / 2)
    if not 0.0 < float(wn_arr) < 1.0:
        raise ValueError(f"Butterworth cut-off must satisfy 0 < wn < 1 (a fraction of the Nyquist frequency), got {wn}")
    n = int(order)
    # analog prototype (scipy.signal.buttap)
    m = np.arange(-n + 1, n, 2, dtype=np.float64)
    poles = -np.exp(1j * np.pi * m / (2 * n))
    zeros = np.asarray([], dtype=np.float64)
    gain = 1.0
    # pre-warped cut-off (iirfilter with fs = 2) and low-pass scaling (lp2lp_zpk)
    fs = 2.0
    wo = float(2 * fs * np.tan(np.pi * wn_arr / fs))
    degree = poles.shape[0] - zeros.shape[0]
    zeros, poles, gain = wo * zeros, wo * poles, gain * wo**degree
    # bilinear transform (bilinear_zpk)
    fs2 = 2.0 * fs
    z_z = np.concatenate(((fs2 + zeros) / (fs2 - zeros), -np.ones(degree)))
    p_z = (fs2 + poles) / (fs2 - poles)
    k_z = gain * np.real(np.prod(fs2 - zeros) / np.prod(fs2 - poles))
    # zpk2tf
    k = np.asarray(k_z, dtype=np.result_type(np.real(z_z), np.real(p_z), k_z))
    return np.multiply(k, _poly(z_z)), _poly(p_z)


def _poly(roots: np.ndarray) -> np.ndarray:
    """Polynomial coefficients of the given roots, highest power first (scipy's ``_polyutils.poly``)."""
    a = np.ones((1,), dtype=roots.dtype)
    one = np.ones_like(roots[0])
    for root in roots:
        a = np.convolve(a, np.stack((one, -root)), mode="full")
    if np.iscomplexobj(a):
        r = np.asarray(roots, dtype=np.complex128)
        if np.all(np.sort(np.imag(r)) == np.sort(np.imag(np.conj(r)))):
            a = np.asarray(np.real(a), copy=True)
    return a


def _normalized_rows(b: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficient rows (m, n) of b and a, zero-padded to one length n and divided by each row's a[0]."""
    b = np.atleast_2d(np.asarray(b, dtype=np.float64))
    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    if np.any(a[:, 0] == 0.0):
        raise ValueError("the leading denominator coefficient a[0] must not be 0")
    n = max(a.shape[1], b.shape[1])
    b = np.pad(b, ((0, 0), (0, n - b.shape[1])))
    a = np.pad(a, ((0, 0), (0, n - a.shape[1])))
    return b / a[:, :1], a / a[:, :1]


def _normalized(b: np.ndarray, a: np.ndarray) -> tuple[list[float], list[float]]:
    """One filter's b and a as :func:`_normalized_rows` gives them, as Python floats."""
    bn, an = _normalized_rows(np.ravel(b), np.ravel(a))
    return bn[0].tolist(), an[0].tolist()


def _filter_1d(b: list[float], a: list[float], x: list[float], z: list[float]) -> tuple[list[float], list[float]]:
    """scipy's direct-form-II-transposed loop on Python floats (IEEE doubles, no fused multiply-add).

    :func:`lfilter_many` runs the same loop with a vector operation per sample across filters; for
    one signal this scalar loop is 20x faster (0.9 ms against 19 ms for 1531 samples, 4th order)."""
    order = len(b) - 1
    y = [0.0] * len(x)
    if order == 0:
        b0 = b[0]
        return [xn * b0 for xn in x], []
    z = list(z)
    b0, last_b, last_a = b[0], b[order], a[order]
    middle = range(order - 1)
    for k, xn in enumerate(x):
        yn = z[0] + b0 * xn
        for i in middle:
            z[i] = z[i + 1] + xn * b[i + 1] - yn * a[i + 1]
        z[order - 1] = xn * last_b - yn * last_a
        y[k] = yn
    return y, z


def lfilter(b, a, x: np.ndarray, zi: np.ndarray | None = None, axis: int = 0
            ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Filter ``x`` along ``axis`` with the IIR filter (b, a); ``scipy.signal.lfilter`` bit for bit.

    Parameters
    ----------
    b, a : array_like
        Numerator and denominator coefficients in z^-1 (a[0] != 0).
    x : ndarray
        Signal(s), 1-D or 2-D.
    zi : ndarray, optional
        Initial delay state, shape of ``x`` with ``axis`` of length max(len(a), len(b)) - 1.
    axis : int
        Axis of time.

    Returns
    -------
    y : ndarray
        The filtered signal; with ``zi`` also the final state ``zf``: ``(y, zf)``.
    """
    bn, an = _normalized(b, a)
    order = len(bn) - 1
    xm = np.moveaxis(np.asarray(x, dtype=np.float64), axis, 0)
    cols = xm.reshape(xm.shape[0], -1)
    if zi is None:
        zm = np.zeros((order, cols.shape[1]))
    else:
        zm = np.moveaxis(np.asarray(zi, dtype=np.float64), axis, 0)
        zm = np.broadcast_to(zm.reshape(order, -1) if zm.size else zm, (order, cols.shape[1]))
    y = np.empty_like(cols)
    zf = np.empty((order, cols.shape[1]))
    for j in range(cols.shape[1]):
        out, state = _filter_1d(bn, an, cols[:, j].tolist(), zm[:, j].tolist())
        y[:, j] = out
        zf[:, j] = state
    y = np.moveaxis(y.reshape(xm.shape), 0, axis)
    if zi is None:
        return y
    return y, np.moveaxis(zf.reshape((order,) + xm.shape[1:]), 0, axis)


def lfilter_many(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Many IIR filters of one order on one signal (or one signal each), from rest.

    Row ``i`` of the result is ``scipy.signal.lfilter(b[i], a[i], x)`` (or ``x[i]``), bit for bit:
    the same loop as :func:`lfilter`, each sample one vector operation across the filters (for the
    sizing screen's motor loops, hundreds of loop-parameter bins on one demand).

    Parameters
    ----------
    b, a : ndarray (m, nb), (m, na)
        Coefficients of the m filters (a[:, 0] != 0).
    x : ndarray (N,) or (m, N)

    Returns
    -------
    ndarray (m, N)
    """
    b, a = _normalized_rows(b, a)
    m, order = b.shape[0], b.shape[1] - 1
    xs = np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=np.float64), (m, np.shape(x)[-1])).T)
    if order == 0:
        return (xs * b[:, 0]).T
    bt, at = np.ascontiguousarray(b.T), np.ascontiguousarray(a.T)  # (n, m): one row per coefficient
    z = np.zeros((order, m))
    y = np.empty_like(xs)
    for k in range(xs.shape[0]):
        xn = xs[k]
        yn = z[0] + bt[0] * xn
        for i in range(order - 1):
            z[i] = z[i + 1] + xn * bt[i + 1] - yn * at[i + 1]
        z[order - 1] = xn * bt[order] - yn * at[order]
        y[k] = yn
    return y.T


def lfilter_zi(b, a) -> np.ndarray:
    """Initial state of the step response's steady state (``scipy.signal.lfilter_zi``)."""
    bn, an = (rows[0] for rows in _normalized_rows(np.ravel(b), np.ravel(a)))
    n = bn.size
    companion = np.zeros((n - 1, n - 1))
    companion[0, :] = -an[1:] / an[0]
    companion[list(range(1, n - 1)), list(range(0, n - 2))] = 1
    return np.linalg.solve(np.eye(n - 1) - companion.T, bn[1:] - an[1:] * bn[0])


def filtfilt(b, a, x: np.ndarray, axis: int = 0, padlen: int | None = None) -> np.ndarray:
    """Zero-phase forward-backward filter with odd extension (``scipy.signal.filtfilt`` with
    ``padtype="odd"``, ``method="pad"``), bit for bit.

    Parameters
    ----------
    b, a : array_like
        Filter coefficients.
    x : ndarray
        Signal(s) [any unit], 1-D or 2-D, time along ``axis``.
    axis : int
    padlen : int, optional
        Samples of odd extension at each end (default 3 max(len(a), len(b))), less than the length.

    Returns
    -------
    ndarray
        The filtered signal, same shape as ``x``.
    """
    xm = np.moveaxis(np.asarray(x, dtype=np.float64), axis, 0)
    edge = 3 * max(np.size(a), np.size(b)) if padlen is None else int(padlen)
    if xm.shape[0] <= edge:
        raise ValueError(f"The length of the input vector x must be greater than padlen, which is {edge}.")
    if edge > 0:
        ext = np.concatenate((2 * xm[0:1] - xm[edge:0:-1], xm, 2 * xm[-1:] - xm[-2:-(edge + 2):-1]), axis=0)
    else:
        ext = xm
    zi = lfilter_zi(b, a).reshape((-1,) + (1,) * (xm.ndim - 1))
    y, _ = lfilter(b, a, ext, zi=zi * ext[0:1], axis=0)
    y, _ = lfilter(b, a, y[::-1], zi=zi * y[-1:], axis=0)
    y = y[::-1]
    if edge > 0:
        y = y[edge:-edge]
    return np.moveaxis(y, 0, axis)
