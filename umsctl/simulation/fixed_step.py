r"""One step of the fixed-step integrators ``rk4`` and ``etd2``.

Each stepper advances :math:`\dot y = F(t, y)` from (t, y) over h, given :math:`f = F(t, y)`
(the simulator evaluates F at every step end anyway, for its cubic Hermite output, and hands
it to the next step).

``etd2`` treats the closed loop as its linearisation plus a remainder: the linear part
(:math:`L = \partial F/\partial y`, the exact closed-loop Jacobian of
:mod:`umsctl.simulation.jacobian`, refreshed every ``jacobian_every`` steps) is integrated
exactly by matrix exponentials and the remainder :math:`N = F - Ly` by exponential time
differencing of order 2 (Cox & Matthews 2002, ETD2RK). What that buys for a flexible model:

* **no stability limit from the flexible modes**: a mode of L at any frequency, damped or
  not, is propagated by :math:`e^{hL}` itself, so a step far beyond :math:`1/\omega` stays
  stable where an explicit method blows up;
* **no numerical damping or phase error on them**: unlike the A-stable implicit methods
  (trapezoidal rule: frequency too low by :math:`(\omega h)^2/12`; L-stable Rosenbrock or
  Radau: unresolved modes damped out), a linear mode keeps its frequency and damping exactly,
  so the spillover of lightly damped modes is not hidden by the integrator;
* **accuracy**: exact for a linear time-invariant closed loop (a test holds this to rounding
  at :math:`\omega h = 10`); otherwise second order in h, with an error constant set by the
  remainder, the part of the dynamics the linearisation at the last refresh misses
  (nonlinearity, time dependence of the reference, saturation). The tests measure the
  order on nonlinear closed loops against a tight reference (docs/simulation.md).

The cost per step is two evaluations of F (one at the end, shared with the next step and with
the output interpolation) and five matrix-vector products; each refresh adds one closed-loop
Jacobian and one exponential of a (3N x 3N) matrix.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

Rhs = Callable[[float, np.ndarray], np.ndarray]


class RK4:
    """Classical fourth-order Runge-Kutta: 3 new evaluations of F per step (plus the end point)."""

    def __init__(self, rhs: Rhs):
        self.rhs = rhs

    def step(self, t: float, y: np.ndarray, f: np.ndarray, h: float) -> np.ndarray:
        rhs = self.rhs
        k2 = rhs(t + 0.5 * h, y + 0.5 * h * f)
        k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = rhs(t + h, y + h * k3)
        return y + (h / 6.0) * (f + 2.0 * (k2 + k3) + k4)


class ETD2:
    r"""Exponential time differencing of order 2 (Cox & Matthews 2002, ETD2RK) about the
    closed-loop linearisation.

    With L = dF/dy at a refresh point and the remainder :math:`N(t, y) = F(t, y) - Ly`:

    .. math:: a = e^{hL}y_n + h\varphi_1(hL)N_n, \qquad
       y_{n+1} = a + h\varphi_2(hL)\,\big(N(t_n + h, a) - N_n\big),

    :math:`\varphi_1(z) = (e^z - 1)/z`, :math:`\varphi_2(z) = (e^z - 1 - z)/z^2`, all three from
    one matrix exponential of a (3N x 3N) block matrix at each refresh. The linear part is
    integrated exactly: a flexible mode of the linearisation keeps its frequency and damping at
    any step (no numerical damping, no phase error), and only the remainder N, what the
    linearisation at the refresh point misses, is approximated (order 2 in h).

    Parameters
    ----------
    rhs : callable
        F(t, y), shape (N,).
    jacobian : callable
        dF/dy (t, y), shape (N, N).
    jacobian_every : int
        Re-linearise every this many steps (>= 1), and whenever h changes.
    """

    def __init__(self, rhs: Rhs, jacobian: Callable[[float, np.ndarray], np.ndarray], jacobian_every: int = 1):
        self.rhs, self.jacobian, self.every = rhs, jacobian, int(jacobian_every)
        self.jacobians = 0
        self._steps = 0
        self._L: np.ndarray | None = None
        self._phi: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._h = math.nan

    def step(self, t: float, y: np.ndarray, f: np.ndarray, h: float) -> np.ndarray:
        if self._L is None or self._steps % self.every == 0:
            self._L = self.jacobian(t, y)
            self.jacobians += 1
            self._phi = None
        if self._phi is None or h != self._h:
            self._phi = phi_functions(h * self._L)
            self._h = h
        self._steps += 1
        E, P1, P2 = self._phi
        L = self._L
        n0 = f - L @ y
        a = E @ y + h * (P1 @ n0)
        n1 = self.rhs(t + h, a) - L @ a
        return a + h * (P2 @ (n1 - n0))

    def refresh(self) -> None:
        """Linearise again at the next step."""
        self._L = None


@functools.cache
def _blas_threads():
    """threadpoolctl's view of the loaded BLAS libraries, scanned once (1.4 ms a scan; 20 us a limit)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def phi_functions(Z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(e^Z, phi_1(Z), phi_2(Z)) of a square matrix Z, from the exponential of [[Z, I, 0], [0, 0, I], [0, 0, 0]].

    The exponential runs on one BLAS thread: at these sizes (3N <= a few hundred) OpenBLAS's
    threads only add synchronisation, and on a busy machine they made one exponential of a
    12 x 12 matrix take 14 ms instead of 0.06 ms (a cart-pole run: 0.80 s of CPU against 0.28 s).
    """
    from scipy.linalg import expm

    n = Z.shape[0]
    big = np.zeros((3 * n, 3 * n))
    big[:n, :n] = Z
    big[:n, n:2 * n] = np.eye(n)
    big[n:2 * n, 2 * n:] = np.eye(n)
    with _blas_threads().limit(limits=1, user_api="blas"):
        X = expm(big)
    return X[:n, :n], X[:n, n:2 * n], X[:n, 2 * n:]
