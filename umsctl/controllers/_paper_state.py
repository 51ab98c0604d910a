r"""Shared pieces of the Section-5 baselines (PD, SMC, LQR): the paper's error state and gains.

The baselines are written in the paper's coordinates :math:`\bar q = (q_r, \theta_L, \delta_1,
\dots, \delta_N)` (Eq. 31) with the state of Eq. 44 in interleaved order

.. math:: x = [q_r, \dot q_r, \theta_L, \dot\theta_L, \delta_1, \dot\delta_1, \dots], \qquad
   x_e = x - x_d, \quad x_d = [\pi/2, 0, \pi/4, 0, 0, \dots] \text{ (Eq. 45)},

while the simulator integrates the plant in its own coordinates
:math:`q = (\theta_J, \theta_L, \delta_1, \dots)` with :math:`q = T\bar q` (constant T). A
linear gain row :math:`k` on :math:`\bar q` is the row :math:`T^{-T}k` on :math:`q`, so the
controllers convert their gains once and never transform states inside ``evaluate``.

A plant without the paper's coordinates (no flexible link: the cart-pole, the Pendubot) uses
its own coordinates instead (T = I, :func:`error_coordinates`); the state keeps Eq. 44's
interleaved order, and the gains and the set point must then be given (the paper's are for
the SFLFJM).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from umsctl.exceptions import ModelError, ParameterError
from umsctl.plant.base import Plant
from umsctl.plant.coordinates import TransformedPlant, tip_coordinates
from umsctl.trajectories import Reference, Regulation


def _fmt(value: object) -> str:
    """Value as it appears in an error message (lists for arrays)."""
    try:
        return str(np.asarray(value, dtype=float).tolist())
    except (TypeError, ValueError):
        return repr(value)


def positive_vector(name: str, value: Sequence[float] | np.ndarray | None, default: Sequence[float],
                    labels: Sequence[str]) -> np.ndarray:
    """A gain vector with one positive finite entry per label.

    Parameters
    ----------
    name : str
        Name of the gain in error messages (``"kp"``, ``"c"``, ``"Q"``, ...).
    value : array_like or None
        The user's gains; None selects ``default``.
    default : sequence of float
        The paper's gains, valid only if it has ``len(labels)`` entries (the paper's plant has
        N = 2 modes); for another number of modes the gains must be given.
    labels : sequence of str
        What each entry multiplies, for the messages.

    Returns
    -------
    numpy.ndarray, shape (len(labels),)

    Raises
    ------
    ParameterError
        Wrong length, non-finite or non-positive entries, or no gains for N != 2 modes.
    """
    n = len(labels)
    if value is None:
        if len(default) != n:
            raise ParameterError(f"the paper's {name} has {len(default)} entries (2 modes); this plant needs "
                                 f"{n} ({', '.join(labels)}): give {name} explicitly")
        return np.array(default, dtype=float)
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be {n} positive finite numbers ({', '.join(labels)}), "
                             f"got {value!r}") from None
    if x.shape != (n,) or not np.all(np.isfinite(x)) or np.any(x <= 0.0):
        raise ParameterError(f"{name} must be {n} positive finite numbers ({', '.join(labels)}), got {_fmt(value)}")
    return x


def error_coordinates(plant: Plant) -> TransformedPlant:
    """The coordinates of the error state: the paper's (Eq. 31) when the plant has them, else
    the plant's own as a :class:`~umsctl.plant.coordinates.TransformedPlant` with T = I."""
    try:
        return tip_coordinates(plant)
    except ModelError:
        return TransformedPlant(plant, np.eye(plant.n), plant.names)


class PaperErrorState:
    r"""The paper's error state :math:`x_e` (Eq. 44-45) for a plant in its own coordinates.

    Parameters
    ----------
    plant : Plant
        The plant the simulator integrates, coordinates :math:`q = (\theta_J, \theta_L,
        \delta_1, \dots)`, or any plant without a flexible link (then :math:`\bar q = q`,
        see :func:`error_coordinates`).
    q_desired : array_like, shape (n,), optional
        Desired :math:`\bar q_d = (q_r, \theta_L, \delta_1, \dots)` in rad (modal amplitudes in
        m); default :math:`(\pi/2, \pi/4, 0, \dots)`, Eq. 45, for the paper's coordinates
        only (required otherwise). Velocities are desired zero.

    Attributes
    ----------
    tip : TransformedPlant
        The plant in the error state's coordinates, :math:`q = T\bar q`.
    n : int
        Number of coordinates (2 + N modes).
    coordinate_names : tuple of str
        ``("q_r", "theta_L", "delta1", ...)``.
    state_names : tuple of str
        Eq. 44 order, ``("q_r", "q_r_dot", "theta_L", ...)``, length 2n.
    qbar_d : numpy.ndarray, shape (n,)
        Desired paper coordinates.
    q_d : numpy.ndarray, shape (n,)
        The same point in the plant's coordinates, :math:`T\bar q_d`.
    """

    def __init__(self, plant: Plant, q_desired: Sequence[float] | np.ndarray | None = None):
        self.tip = error_coordinates(plant)
        self.n = self.tip.n
        self.coordinate_names = self.tip.names
        self.state_names = tuple(s for name in self.tip.names for s in (name, f"{name}_dot"))
        if q_desired is None:
            if self.tip.names[0] != "q_r":
                raise ParameterError(f"the paper's set point (Eq. 45) is for the SFLFJM; give the desired "
                                     f"position ({', '.join(self.coordinate_names)})")
            qbar_d = np.zeros(self.n)
            qbar_d[:2] = (np.pi / 2, np.pi / 4)
        else:
            try:
                qbar_d = np.array(q_desired, dtype=float)
            except (TypeError, ValueError):
                qbar_d = None
            if qbar_d is None or qbar_d.shape != (self.n,) or not np.all(np.isfinite(qbar_d)):
                raise ParameterError(f"the desired position must be {self.n} finite numbers "
                                     f"({', '.join(self.coordinate_names)}), got {_fmt(q_desired)}")
        self.qbar_d = qbar_d
        self.q_d = self.tip.to_base(qbar_d)

    def plant_rows(self, k: np.ndarray) -> np.ndarray:
        r"""Gain rows on :math:`\bar q` (or :math:`\dot{\bar q}`) as rows on the plant's q.

        :math:`k^T\bar q = k^T T^{-1} q = (T^{-T}k)^T q`.

        Parameters
        ----------
        k : numpy.ndarray, shape (n,) or (m, n)

        Returns
        -------
        numpy.ndarray, same shape as ``k``
        """
        return k @ self.tip.T_inv

    def error(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`x_e = x - x_d` in Eq. 44 order, shape (2n,), from the plant's (q, v)."""
        x = np.empty(2 * self.n)
        x[0::2] = self.tip.from_base(q) - self.qbar_d
        x[1::2] = self.tip.from_base(v)
        return x

    def plant_state(self, x_e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The plant's (q, v), each shape (n,), for an error state ``x_e`` in Eq. 44 order."""
        x_e = np.asarray(x_e, dtype=float)
        return self.tip.to_base(self.qbar_d + x_e[0::2]), self.tip.to_base(x_e[1::2])


def set_point(plant: Plant, reference: Reference | None) -> np.ndarray | None:
    r"""The desired :math:`\bar q_d` of a regulation reference, for the baselines.

    PD, SMC and LQR of Section 5 are regulators: the reference must be a constant set point
    (:class:`~umsctl.trajectories.Regulation`). It may be written in the paper's coordinates
    :math:`(q_r, \theta_L, \delta_1, \dots)`, in the plant's own (then converted with
    :math:`T^{-1}`), or carry no names (then it is taken as the paper's coordinates).

    Parameters
    ----------
    plant : Plant
        The plant the simulator integrates.
    reference : Reference or None
        None selects the paper's :math:`(\pi/2, \pi/4, 0, \dots)`.

    Returns
    -------
    numpy.ndarray, shape (n,), or None

    Raises
    ------
    ParameterError
        A time-varying reference, or one in other coordinates or of the wrong size.
    """
    if reference is None:
        return None
    if not isinstance(reference, Regulation):
        raise ParameterError(f"the PD, SMC and LQR baselines regulate to a constant set point (Section 5): "
                             f"give a regulation reference, got {type(reference).__name__}")
    q_d = reference.derivatives(0.0)[0]
    names = None if reference.names is None else tuple(reference.names)
    tip = error_coordinates(plant)
    if names is None or names == tip.names:
        return q_d
    if names == plant.names:
        return tip.from_base(q_d)
    raise ParameterError(f"the reference is in coordinates ({', '.join(names)}); the baselines take "
                         f"({', '.join(tip.names)}) or ({', '.join(plant.names)})")
