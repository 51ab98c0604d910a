r"""The reference interface: desired coordinates and their time derivatives.

A reference gives, at time t, the desired configuration and its first three derivatives in
the coordinates of the plant a controller is *designed* in (for the SFLFJM backstepping
designs, the paper's :math:`(q_r, \theta_L, \delta_1, \delta_2)`):

.. math:: q_d(t),\quad \dot q_d(t),\quad \ddot q_d(t),\quad \dddot q_d(t).

In the notation of Eq. 5-6, :math:`X_d = (q_{sd}, p_{sd}, q_{xd}, p_{xd})` with
:math:`p_d = \dot q_d` (velocities), the desired input is :math:`u_d = \ddot q_{xd}` and
:math:`\dot p_{sd} = \ddot q_{sd}`. The jerk is needed because :math:`\dot\Omega` contains
:math:`\dot u_d` and :math:`\dot p_{sd}`'s derivative.

A tracking reference for an underactuated plant should satisfy Eq. 6,
:math:`\ddot q_{sd} = f(q_d, \dot q_d) + g(q_d) u_d` (check it with
:meth:`umsctl.ums.UMSForm.eq6_residual`); the backstepping controller stays exact (Eq. 21
holds) for any reference that is three times differentiable, consistent or not, but only a
consistent one can be tracked with zero error.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from umsctl.exceptions import ParameterError


class Reference(ABC):
    """Desired trajectory :math:`t \\mapsto (q_d, \\dot q_d, \\ddot q_d, \\dddot q_d)`.

    Attributes
    ----------
    n : int
        Number of coordinates.
    names : tuple of str or None
        Coordinate names the reference is written in (checked by controllers against their
        design plant), or None if unspecified.
    """

    n: int
    names: tuple[str, ...] | None = None

    @abstractmethod
    def derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Desired (q_d, v_d, a_d, j_d) at time t (s), each shape (n,), SI units (rad, rad/s, ...).

        Controllers read but never modify the returned arrays.
        """

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, v_d, a_d) at time t."""
        q, v, a, _ = self.derivatives(t)
        return q, v, a


class Regulation(Reference):
    """Constant set point: :math:`q_d(t) = q^\\star`, all derivatives zero (Section 5).

    Parameters
    ----------
    q_d : array_like, shape (n,)
        The set point (finite).
    names : sequence of str, optional
        Coordinate names of ``q_d``.
    """

    def __init__(self, q_d, names: tuple[str, ...] | list[str] | None = None):
        q = np.array(q_d, dtype=float).reshape(-1)
        if q.size == 0 or not np.all(np.isfinite(q)):
            raise ParameterError(f"set point must be finite numbers, got {np.asarray(q_d).tolist()}")
        if names is not None and len(names) != q.size:
            raise ParameterError(f"set point has {q.size} values but {len(names)} names ({', '.join(names)})")
        self.n = q.size
        self.names = None if names is None else tuple(names)
        zero = np.zeros(self.n)
        for x in (q, zero):
            x.flags.writeable = False
        self._values = (q, zero, zero, zero)

    def derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self._values
