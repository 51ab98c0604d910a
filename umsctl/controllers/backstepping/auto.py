r"""Default design of block backstepping for any Class-II plant: K, c1, c2 and lambda together.

The closed loop of Eq. 21 linearised at a rest point has the eigenvalues of the z-dynamics
(:meth:`~umsctl.controllers.backstepping.law.BlockBackstepping.z_dynamics`, set by c1, c2,
lambda) and those of the internal dynamics (:func:`~.design.internal_dynamics`, set by K). Both
can be made stable and fast, yet the loop escapes in a millisecond when the commanded motion
drives the algebraic loop of Eq. 20, :math:`(I - Kb)u = \dots`, through its singular set
(docs/robots.md). The design therefore chooses, from the plant at the target:

1. **K and T** by :func:`~.design.design_gain` for each margin of :data:`MARGINS` (or the one
   given): the smallest internal-dynamics abscissa with :math:`\sigma_{min}(I - Kb_0) \ge` margin
   (:math:`b_0` the b of Eq. 20 at rest), over the output's time constant T too unless it is given;
2. **c1, c2, lambda** by :func:`z_gains`: the z-dynamics (characteristic polynomial
   :math:`s^3 + (c_1 + c_2)s^2 + (c_1c_2 + 1 + \lambda)s + \lambda c_2`) with a triple pole at
   :math:`-\omega`, for :math:`\omega` on a ladder from the plant's own fastest time scale
   :math:`\omega_{max} = \max_i |\operatorname{Re}\lambda_i(A)|` over the open-loop eigenvalues
   with :math:`|\operatorname{Re}\lambda| >` :data:`DAMPED` :math:`|\lambda|` (the fastest
   exponential time scale of the plant; if there is none, the slowest nonzero
   :math:`|\lambda|`, the first vibration mode: the z-dynamics no faster than the plant moves
   by itself) down by factors of 2 to :data:`OMEGA_MIN`;
3. **the pair**: the candidates are ranked by their linear decay rate
   :math:`\min(\omega, |\max\operatorname{Re}\lambda_{int}|)` (ties: the larger margin), and the
   first whose closed loop, simulated without saturation from the start state over
   :math:`T_h = \max(10/\omega_{min}, 3/\text{rate})` (:math:`\omega_{min}` the smallest nonzero
   :math:`|\lambda_i(A)|`; clipped to [:data:`HORIZON_MIN`, :data:`HORIZON_MAX`] s), does not
   diverge, keeps :math:`|\det(I - Kb)| \ge` :data:`LOOP_FLOOR` along the motion, and
   ends with a state error smaller than it started with (or, tracking from the reference, than the
   reference's own motion over the horizon), is taken.

What it guarantees: locally exponential stability at the target (all linearised eigenvalues
negative: Eq. 21's and the internal ones), and, along the simulated motion from the given start,
the margin :math:`|\det(I - Kb)| \ge` :data:`LOOP_FLOOR`. It does not guarantee a region
of attraction beyond that start. Gains the caller gives are kept (only the rest is chosen);
with one candidate left nothing is simulated.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from umsctl.exceptions import ParameterError

#: Margins on sigma_min(I - K b0) tried, largest first.
MARGINS = (1.0, 0.7, 0.5, 0.3, 0.2, 0.1)
#: Smallest z-dynamics rate of the ladder, 1/s (a triple pole needs omega > 0.612 1/s for c1 > 0).
OMEGA_MIN = 0.7
#: |Re lambda| / |lambda| above which an open-loop eigenvalue is a real (exponential) time scale.
DAMPED = 1e-3
#: Ratio of successive z-rates of the ladder.
LADDER_STEP = 2.0 ** 0.5
#: Bounds of the check horizon, s.
HORIZON_MIN, HORIZON_MAX = 0.5, 10.0
#: Decay (e-folds) of the candidate's linear rate the check run covers at least.
EFOLDS = 3.0
#: Smallest |det(I - K b)| admitted along the check run (Eq. 20 then amplifies its right side at
#: most 10 times; dimensionless for rotations).
LOOP_FLOOR = 0.1


def z_gains(omega: float) -> tuple[float, float, float]:
    r"""(c1, c2, lambda) giving Eq. 21's z-dynamics a triple pole at :math:`-\omega` (1/s).

    Matching :math:`s^3 + (c_1 + c_2)s^2 + (c_1c_2 + 1 + \lambda)s + \lambda c_2 = (s + \omega)^3`
    gives :math:`(c_2 - \omega)^3 = c_2`, :math:`c_1 = 3\omega - c_2`, :math:`\lambda = \omega^3/c_2`.

    Raises
    ------
    ParameterError
        omega too small for a positive c1 (below about 0.612 1/s).
    """
    w = float(omega)
    c2 = brentq(lambda x: (x - w) ** 3 - x, w, w + 1.0 + w)
    c1 = 3.0 * w - c2
    if not c1 > 0.0:
        raise ParameterError(f"no positive c1 places a triple z-pole at -{w:g} 1/s (needs omega > 0.612 1/s)")
    return c1, c2, w ** 3 / c2


def check_horizon(open_loop_horizon: float, rate: float) -> float:
    """The check run's length (s): the longer of ``open_loop_horizon`` and :data:`EFOLDS` / ``rate``
    (rate in 1/s), clipped to [:data:`HORIZON_MIN`, :data:`HORIZON_MAX`]."""
    return float(np.clip(max(open_loop_horizon, EFOLDS / rate), HORIZON_MIN, HORIZON_MAX))


def omega_ladder(eigenvalues: np.ndarray) -> tuple[list[float], float]:
    """The z-rates tried (1/s, fastest first) and 10 times the slowest open-loop time scale (s)."""
    ev = np.asarray(eigenvalues, dtype=complex)
    mags = np.abs(ev)
    tol = 1e-6 * max(1.0, float(mags.max(initial=0.0)))
    nonzero = mags[mags > tol]
    real = np.abs(ev.real)
    damped = (mags > tol) & (real > DAMPED * mags)
    slowest = float(nonzero.min()) if nonzero.size else 1.0
    w_max = max(float(real[damped].max()) if np.any(damped) else slowest, 2.0 * OMEGA_MIN)
    ladder, w = [], w_max
    while w >= OMEGA_MIN:
        ladder.append(w)
        w /= LADDER_STEP
    return ladder, 10.0 / slowest


def linear_rate(K_abscissa: float, c1: float, c2: float, lam: float) -> float:
    """Decay rate (1/s) of the slower of the z-dynamics and the internal dynamics (abscissa in 1/s)."""
    A = np.array([[0.0, 1.0, 0.0], [-lam, -c1, 1.0], [0.0, -1.0, -c2]])
    return float(min(-np.max(np.linalg.eigvals(A).real), -K_abscissa))


def check_run(controller, start: np.ndarray, horizon: float) -> dict:
    r"""Simulate ``controller`` from ``start`` (design coordinates, interleaved, (2n,)) for
    ``horizon`` s and judge it (the rule of the module doc).

    Returns
    -------
    dict
        ``passed`` (bool), ``diverged``, ``min_abs_det`` (:math:`\min|\det(I - Kb)|` along the
        run; None if nothing was evaluated), ``rest_abs_det`` (at rest, :math:`|\det(I - Kb_0)|`,
        :func:`~.design.rest_loop_gain`), ``error_ratio``
        (:math:`|x_e(T_h)|` over the larger of :math:`|x_e(0)|` and the reference's motion
        :math:`|x_d(T_h) - x_d(0)|`; None for a diverged run).
    """
    from umsctl.controllers.backstepping.design import rest_loop_gain
    from umsctl.simulation.simulator import SimulationSettings, simulate

    design = controller.design_plant
    x = np.asarray(start, dtype=float).reshape(-1, 2)
    to_base = getattr(design, "to_base", None)
    q0, v0 = (x[:, 0], x[:, 1]) if to_base is None else (to_base(x[:, 0]), to_base(x[:, 1]))
    ref = controller.reference
    x_d0 = np.concatenate(ref.derivatives(0.0)[:2])
    e0 = float(np.linalg.norm(np.concatenate([x[:, 0], x[:, 1]]) - x_d0))
    scale = max(e0, float(np.linalg.norm(np.concatenate(ref.derivatives(horizon)[:2]) - x_d0)))
    bound = max(1e3, 1e3 * e0)
    settings = SimulationSettings(t_final=horizon, rtol=1e-6, atol=1e-9, output_rate=max(20.0, 40.0 / horizon),
                                  max_state_norm=bound)
    controller.reset_loop_margin()
    result = simulate(controller.plant, controller, q0, v0, settings)
    rest = abs(float(np.linalg.det(np.eye(controller.nx) - controller.K @ rest_loop_gain(
        controller.form, ref.derivatives(0.0)[0], controller.T))))
    seen = controller.loop_margin_seen
    ratio = np.inf
    if not result.diverged and result.t.size:
        T = float(result.t[-1])
        qd, vd = ref.derivatives(T)[:2]
        qT, vT = result.q[-1], result.v[-1]
        if to_base is not None:
            qT, vT = design.from_base(qT), design.from_base(vT)
        ratio = float(np.linalg.norm(np.concatenate([qT - qd, vT - vd]))) / max(scale, 1e-300)
    passed = bool(not result.diverged and seen >= LOOP_FLOOR and ratio < 1.0)
    controller.reset_loop_margin()
    return {"passed": passed, "diverged": bool(result.diverged), "min_abs_det": _finite(seen),
            "rest_abs_det": rest, "error_ratio": _finite(ratio)}


def _finite(x: float) -> float | None:
    """x as a float, None if it is not finite (JSON has no inf)."""
    return float(x) if np.isfinite(x) else None
