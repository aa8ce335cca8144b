"""Derivatives of sampled signals along axis 0 on non-uniform time grids (used by
``hybrid8 id``, ``plan`` and ``energy``).

Differentiation (when rates are absent), per joint, on the possibly non-uniform time grid
    * velocity: ``numpy.gradient(x, t, edge_order=2)``, second-order accurate on any grid, the
      ends included (error h^2/6 x''' inside, h^2/3 x''' at the two end samples, uniform h).
    * acceleration from positions: the second derivative at each sample of the cubic through
      four neighbouring samples, averaged over the two stencils (i-2..i+1 and i-1..i+2;
      shifted inward at the ends). Second-order accurate on any grid, the ends included; on a
      uniform grid it is the classic ``(x[i-1] - 2 x[i] + x[i+1]) / h^2`` (error h^2/12 x'''')
      inside and ``(2 x0 - 5 x1 + 4 x2 - x3) / h^2`` (error 11/12 h^2 x'''') at the ends.
      Applying ``numpy.gradient`` twice, the obvious alternative, is only first-order accurate
      in the two end samples at each end (measured: at 801 samples of a 0.5 Hz sinusoid its end
      error is 140 times its interior error) and in the interior of irregular grids; this
      scheme is not.
    * acceleration from given velocities: ``numpy.gradient(dx, t, edge_order=2)``.
    Finite differences amplify noise (as 1/h^2 for accelerations): filter measured data first.

"""
from __future__ import annotations

import numpy as np

__all__ = ["velocity", "acceleration"]


def velocity(t, x) -> np.ndarray:
    """d x / d t along axis 0 of ``x`` (n, ...), n >= 3: the three-point formulas of
    ``numpy.gradient(x, t, edge_order=2)`` for a non-uniform grid (used on every grid, so that
    a value depends only on its neighbours, not on whether a block's steps happen to be equal):
    second-order accurate on any strictly increasing grid, the ends included."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(x, dtype=float)
    if t.shape[0] < 3:
        raise ValueError("velocity: at least 3 samples are needed")
    tail = (1,) * (f.ndim - 1)
    dx = np.diff(t)
    out = np.empty_like(f)
    dx1, dx2 = dx[:-1].reshape((-1,) + tail), dx[1:].reshape((-1,) + tail)
    a = -dx2 / (dx1 * (dx1 + dx2))
    b = (dx2 - dx1) / (dx1 * dx2)
    c = dx1 / (dx2 * (dx1 + dx2))
    out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    dx1, dx2 = dx[0], dx[1]
    out[0] = (-(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2)) * f[0] + (dx1 + dx2) / (dx1 * dx2) * f[1]
              - dx1 / (dx2 * (dx1 + dx2)) * f[2])
    dx1, dx2 = dx[-2], dx[-1]
    out[-1] = (dx2 / (dx1 * (dx1 + dx2)) * f[-3] - (dx2 + dx1) / (dx1 * dx2) * f[-2]
               + (2.0 * dx2 + dx1) / (dx2 * (dx1 + dx2)) * f[-1])
    return out


def acceleration(t, x) -> np.ndarray:
    """d^2 x / d t^2 along axis 0 of ``x`` (n, ...), n >= 4: at each sample, the second
    derivative of the cubic through four neighbouring samples, averaged over the stencils
    starting at i-2 and i-1 (clipped to the ends). Second-order accurate on any grid, ends
    included; on a uniform grid the interior value is (x[i-1] - 2 x[i] + x[i+1]) / h^2."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n = t.shape[0]
    if n < 4:
        raise ValueError("acceleration: at least 4 samples are needed")
    i = np.arange(n)
    total = np.zeros_like(x)
    tail = (1,) * (x.ndim - 1)
    for start in (np.clip(i - 2, 0, n - 4), np.clip(i - 1, 0, n - 4)):
        s = [t[start + k] - t for k in range(4)]            # offsets of the stencil, (n,) each
        sum_s = s[0] + s[1] + s[2] + s[3]
        # Lagrange basis L_k(x) = prod_{j != k} (x - s_j) / (s_k - s_j):
        # L_k''(0) = -2 (sum_{j != k} s_j) / prod_{j != k} (s_k - s_j)
        for k in range(4):
            others = [s[j] for j in range(4) if j != k]
            weight = -2.0 * (sum_s - s[k]) / ((s[k] - others[0]) * (s[k] - others[1])
                                                * (s[k] - others[2]))
            total += weight.reshape((n,) + tail) * x[start + k]
    return 0.5 * total
