r"""Natural frequencies of the linearised undamped plant.

About a configuration :math:`q_0` at rest, :math:`M(q_0)\,\ddot x + K x = 0` with
:math:`K = \partial h/\partial q\,(q_0, 0)`, the Hessian of the potential energy (springs,
modal stiffness, gravity). The frequencies solve the symmetric generalised eigenproblem
:math:`K\psi = \omega^2 M\psi`. Rigid-body modes (:math:`\omega^2 = 0`) are counted apart, and
so are unstable ones (:math:`\omega^2 < 0`, e.g. an inverted pendulum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from umsctl.plant.base import Plant


@dataclass(frozen=True)
class NaturalModes:
    """Result of :func:`natural_frequencies`.

    Attributes
    ----------
    frequencies_rad_s : numpy.ndarray, shape (k,)
        The positive natural frequencies in rad/s, ascending.
    rigid_modes : int
        Number of zero-frequency (rigid-body) modes.
    unstable_modes : int
        Number of modes with negative stiffness (divergent).
    """

    frequencies_rad_s: np.ndarray
    rigid_modes: int
    unstable_modes: int


def natural_frequencies(plant: Plant, q: np.ndarray, rtol: float = 1e-9) -> NaturalModes:
    """Natural frequencies of the plant linearised at rest at ``q``.

    Parameters
    ----------
    plant : Plant
        A plant with a symmetric mass matrix (the theta coordinates, not a TransformedPlant).
    q : numpy.ndarray, shape (n,)
        Configuration in the plant's coordinates.
    rtol : float
        Eigenvalues with :math:`|\\omega^2| \\le` rtol * max :math:`|\\omega^2|` count as rigid.
    """
    plant.check_state(q)
    M = plant.mass_matrix(q)
    K = plant.stiffness_matrix(q)
    lam = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), eigvals_only=True)
    scale = max(np.max(np.abs(lam)), np.finfo(float).tiny)
    rigid = np.abs(lam) <= rtol * scale
    return NaturalModes(np.sqrt(lam[~rigid & (lam > 0)]), int(rigid.sum()), int(np.sum(~rigid & (lam < 0))))
