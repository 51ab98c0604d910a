r"""Time derivatives of the mass matrix along a motion, from the plant's analytic derivatives.

Along a motion :math:`q(t)` with :math:`\dot q = v`, :math:`\ddot q = a`:

.. math::
   \dot M = \sum_k \frac{\partial M}{\partial q_k} v_k, \qquad
   \ddot M = \underbrace{\sum_{k,l} \frac{\partial^2 M}{\partial q_k\,\partial q_l} v_k v_l}_{M_{vv}(q, v)}
           + \sum_k \frac{\partial M}{\partial q_k} a_k .

:math:`\dot M` uses :meth:`Plant.mass_matrix_derivatives` (Pinocchio's analytic RNEA
derivatives and the modal layer's closed form). The plant interface has no second
derivatives, so :func:`mass_matrix_second_rate` computes :math:`M_{vv}` as follows, and
this is exactly what is exact:

* :class:`~umsctl.plant.pinocchio_plant.PinocchioPlant`: the modal layer's share is exact,
  :math:`M_{\theta\theta} \mathrel{+}= \delta^T W\delta` gives
  :math:`2\,\dot\delta^T W\dot\delta`. The rigid (Pinocchio) share is one central difference
  of the exact :math:`\dot M_{rigid} = C + C^T` (``computeCoriolisMatrix``) along v, with
  truncation error :math:`O(\epsilon^2)`, about 1e-10 relative; where the rigid inertia is
  constant (the SFLFJM: both joints turn about the base z axis) it is exactly zero, so the
  SFLFJM's :math:`M_{vv}` is exact.
* :class:`~umsctl.plant.coordinates.TransformedPlant` (:math:`\bar M = M(T\bar q)T`):
  :math:`\bar M_{vv}(\bar q, \bar v) = M_{vv}(T\bar q, T\bar v)\,T`, exact if the base is.
* any other plant: one central difference of the analytic :math:`\dot M` along v.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from umsctl.plant.base import Plant
from umsctl.plant.coordinates import TransformedPlant
from umsctl.plant.pinocchio_plant import PinocchioPlant

#: Relative step of the central difference along v (cube root of machine epsilon).
FD_STEP = 6.0e-6


def mass_matrix_rate(plant: Plant, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:math:`\\dot M = \\sum_k \\partial M/\\partial q_k\\, v_k`, shape (n, n), exact."""
    return plant.mass_matrix_derivatives(q) @ v


def _step(v: np.ndarray) -> float:
    return FD_STEP / float(np.max(np.abs(v)))


def mass_matrix_second_rate(plant: Plant, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:math:`M_{vv}(q, v) = \\sum_{k,l} \\partial^2 M/\\partial q_k \\partial q_l\\, v_k v_l`, shape (n, n).

    See the module docstring for which parts are exact. Zero for v = 0.
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if not np.any(v):
        return np.zeros((plant.n, plant.n))
    if isinstance(plant, TransformedPlant):
        return mass_matrix_second_rate(plant.base, plant.T @ q, plant.T @ v) @ plant.T
    if isinstance(plant, PinocchioPlant):
        return _pinocchio_second_rate(plant, q, v)
    eps = _step(v)
    return (mass_matrix_rate(plant, q + eps * v, v) - mass_matrix_rate(plant, q - eps * v, v)) / (2.0 * eps)


def _pinocchio_second_rate(plant: PinocchioPlant, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    nr = plant.nr
    out = np.zeros((plant.n, plant.n))
    qr, vr = q[:nr], v[:nr]
    if nr and np.any(vr):
        eps = _step(vr)
        model, data = plant.model_no_gravity, plant.data_no_gravity
        Cp = pin.computeCoriolisMatrix(model, data, qr + eps * vr, vr).copy()
        Cm = pin.computeCoriolisMatrix(model, data, qr - eps * vr, vr)
        dC = (Cp - Cm) / (2.0 * eps)
        out[:nr, :nr] = dC + dC.T
    for layer in plant.layers:
        dd = v[layer.sd]
        out[layer.it, layer.it] += 2.0 * (dd @ layer.W @ dd)
    return out
