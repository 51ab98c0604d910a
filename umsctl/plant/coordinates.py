r"""Linear changes of coordinates, and the paper's tip coordinates (Eq. 31-40).

With :math:`q = T\bar q` for a constant invertible T, the paper keeps the equations in their
original rows (Eq. 35-38): :math:`\bar M = M T`, :math:`\bar K = K T`, B unchanged, so

.. math:: \bar M(\bar q)\,\ddot{\bar q} + \bar h(\bar q, \dot{\bar q}) = B\tau, \qquad
   \bar M = M(T\bar q)\,T, \quad \bar h(\bar q, \dot{\bar q}) = h(T\bar q, T\dot{\bar q}).

:math:`\bar M` is **not symmetric**; it is the paper's choice and keeps the actuated row
actuated. The momentum of Eq. 40 is :math:`p = \bar M\dot{\bar q} = M\dot q`.

For the SFLFJM (Eq. 31): :math:`q_r = \theta_J + \theta_L + (\phi_1(L)\delta_1 + \dots)/L`,
:math:`\bar q = (q_r, \theta_L, \delta_1, \dots)`. A rigid rotation by :math:`\theta` gives
:math:`q_r = 2\theta` (the definition counts it twice; see docs/model.md).
"""

from __future__ import annotations

import numpy as np

from umsctl.exceptions import ModelError
from umsctl.plant.base import Plant


class TransformedPlant(Plant):
    """A plant in coordinates :math:`\\bar q` with :math:`q = T\\bar q`.

    Parameters
    ----------
    plant : Plant
        The plant in its own coordinates.
    T : numpy.ndarray, shape (n, n)
        Invertible map from the new to the old coordinates.
    names : sequence of str
        Names of the new coordinates.
    """

    def __init__(self, plant: Plant, T: np.ndarray, names: tuple[str, ...]):
        self.base = plant
        self.T = np.asarray(T, dtype=float)
        self.T_inv = np.linalg.inv(self.T)
        self.names = tuple(names)
        self.units = plant.units
        self.B = plant.B
        self.input_names = plant.input_names

    def to_base(self, qbar: np.ndarray) -> np.ndarray:
        """q = T qbar (positions, velocities or accelerations), shape (n,) or (n, k)."""
        return self.T @ qbar

    def from_base(self, q: np.ndarray) -> np.ndarray:
        """qbar = T^-1 q, shape (n,) or (n, k)."""
        return self.T_inv @ q

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return self.base.mass_matrix(self.T @ q) @ self.T

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.base.nonlinear_effects(self.T @ q, self.T @ v)

    def mass_matrix_derivatives(self, q: np.ndarray) -> np.ndarray:
        dM = self.base.mass_matrix_derivatives(self.T @ q)          # [i, j, k] = dM_ij/dq_k
        dM = np.einsum("ijk,kl->ijl", dM, self.T)                   # chain rule in q
        return np.einsum("ikl,kj->ijl", dM, self.T)                 # times T on the right

    def nonlinear_effects_derivatives(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dq, dv = self.base.nonlinear_effects_derivatives(self.T @ q, self.T @ v)
        return dq @ self.T, dv @ self.T

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return self.T_inv @ self.base.forward_dynamics(self.T @ q, self.T @ v, tau)

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Eq. 40: :math:`p = \\bar M\\dot{\\bar q}`, shape (n,)."""
        return self.mass_matrix(q) @ v


def tip_coordinates(plant: Plant) -> TransformedPlant:
    r"""The paper's coordinates :math:`(q_r, \theta_L, \delta_1, \dots)` of Eq. 31.

    The plant must have one actuated joint and one flexible link; :math:`q_r` replaces the
    actuated joint's coordinate: :math:`q_r = q_J + \theta_L + \sum_i\phi_i(L)\delta_i/L`.
    """
    layers = getattr(plant, "layers", None)
    if not layers or len(layers) != 1 or plant.m != 1:
        raise ModelError("the tip coordinates q_r (Eq. 31) need one actuated joint and one flexible link")
    layer = layers[0]
    j = int(np.flatnonzero(plant.B[:, 0])[0])
    Tinv = np.eye(plant.n)
    Tinv[j, layer.it] = 1.0
    Tinv[j, layer.sd] = layer.integrals.tip / layer.spec.length
    names = list(plant.names)
    names[j] = "q_r"
    return TransformedPlant(plant, np.linalg.inv(Tinv), tuple(names))
