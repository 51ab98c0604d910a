r"""Closed-loop simulation of a plant and a controller.

The simulated state is :math:`y = (q, \dot q, \xi)`: plant coordinates, velocities and the
controller's internal states, with

.. math:: \dot q = v, \quad \dot v = M^{-1}(B\,\mathrm{sat}(\tau) - h), \quad
   (\tau, \dot\xi) = k(t, q, v, \xi).

Control is continuous (the law is evaluated wherever the integrator needs it) or digital
(sample-and-hold at ``control_rate`` Hz: tau and xi_dot are computed at the sample instants and
held; xi is integrated with the held xi_dot). Integrators: ``"lsoda"`` (default: switches to
BDF when the loop is stiff, as here with poles beyond -8000 1/s), ``"radau"``, ``"bdf"`` (scipy)
and ``"rk4"`` (fixed step ``dt``). Runs are deterministic: no randomness, fixed tolerances.

A run stops early, and is marked diverged at that time, when the state becomes non-finite or
its norm exceeds ``max_state_norm``; the partial results are kept.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import BDF, LSODA, Radau

from umsctl.controllers.base import Controller
from umsctl.exceptions import ParameterError
from umsctl.plant.base import Plant

_ADAPTIVE = {"lsoda": LSODA, "radau": Radau, "bdf": BDF}
INTEGRATORS = (*_ADAPTIVE, "rk4")


@dataclass(frozen=True)
class SimulationSettings:
    """How to integrate a closed loop.

    Attributes
    ----------
    t_final : float
        Duration in s, > 0.
    integrator : str
        One of ``lsoda``, ``radau``, ``bdf``, ``rk4``.
    rtol, atol : float
        Tolerances of the adaptive integrators (> 0).
    dt : float
        Step of ``rk4`` in s (> 0); also the largest step of the adaptive ones if
        ``max_step`` is not given.
    max_step : float
        Largest step of the adaptive integrators in s (``inf``: no limit).
    control_rate : float or None
        Sample-and-hold rate in Hz; None for continuous-time control.
    output_rate : float
        Rate of the stored time series in Hz.
    torque_limit : float or None
        Symmetric actuator saturation in N m (None: none).
    max_state_norm : float
        Divergence bound on the Euclidean norm of (q, v).
    min_step : float
        An adaptive integrator whose step falls below this (s) and below 1e-6 times the
        largest step it has taken has met a blow-up it cannot follow: the run stops as
        diverged ("step collapsed"). Tiny first steps are not a collapse.
    """

    t_final: float = 5.0
    integrator: str = "lsoda"
    rtol: float = 1e-8
    atol: float = 1e-10
    dt: float = 1e-5
    max_step: float = math.inf
    control_rate: float | None = None
    output_rate: float = 1000.0
    torque_limit: float | None = None
    max_state_norm: float = 1e4
    min_step: float = 1e-9

    def __post_init__(self) -> None:
        for key in ("t_final", "rtol", "atol", "dt", "max_step", "output_rate", "max_state_norm", "min_step"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and value > 0 and not math.isnan(value)):
                raise ParameterError(f"simulation setting {key} must be > 0, got {value!r}")
        for key in ("control_rate", "torque_limit"):
            value = getattr(self, key)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"simulation setting {key} must be > 0, got {value!r}")
        if self.integrator not in INTEGRATORS:
            raise ParameterError(f"unknown integrator {self.integrator!r} (choose from {', '.join(INTEGRATORS)})")


@dataclass
class SimulationResult:
    """Time series of one closed-loop run (SI units).

    Attributes
    ----------
    controller : str
        Controller name.
    names : tuple of str
        Plant coordinate names (n).
    t : numpy.ndarray, shape (T,)
        Output times in s.
    q, v : numpy.ndarray, shape (T, n)
        Coordinates and velocities.
    xi : numpy.ndarray, shape (T, k)
        Controller internal states.
    tau : numpy.ndarray, shape (T, m)
        Applied (saturated) torques in N m.
    diverged : bool
        True if the run stopped early.
    t_diverged : float or None
        Time of divergence in s.
    wall_time : float
        Wall-clock duration of the run in s.
    n_evaluations : int
        Number of right-hand-side evaluations.
    reason : str
        Why the run stopped early ("" when it did not).
    """

    controller: str
    names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    xi: np.ndarray
    tau: np.ndarray
    diverged: bool = False
    t_diverged: float | None = None
    wall_time: float = 0.0
    n_evaluations: int = 0
    reason: str = ""
    settings: SimulationSettings = field(default_factory=SimulationSettings)


class _Progress:
    """Calls ``callback(t)`` at most every 1 % of the run (cheap enough for the hot path)."""

    def __init__(self, callback, t_final: float):
        self.callback, self.step, self.next = callback, t_final / 100.0, 0.0

    def __call__(self, t: float) -> None:
        if t >= self.next:
            self.next = t + self.step
            self.callback(t)


def simulate(plant: Plant, controller: Controller, q0: np.ndarray, v0: np.ndarray,
             settings: SimulationSettings = SimulationSettings(), progress=None) -> SimulationResult:
    """Simulate the closed loop from (q0, v0).

    Parameters
    ----------
    plant : Plant
        The plant to integrate (the controller reads the same coordinates).
    controller : Controller
    q0, v0 : numpy.ndarray, shape (n,)
        Initial coordinates and velocities.
    settings : SimulationSettings
    progress : callable, optional
        ``progress(t)`` is called as simulated time advances (about 100 times a run).

    Returns
    -------
    SimulationResult
    """
    n = plant.n
    plant.check_state(np.asarray(q0, dtype=float), np.asarray(v0, dtype=float))
    y0 = np.concatenate([q0, v0, controller.initial_internal_state()]).astype(float)
    s = settings
    limit = s.torque_limit
    report = _Progress(progress, s.t_final) if progress else None
    counter = [0]
    held = {"tau": None, "xi_dot": None}

    def law(t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tau, xi_dot = controller.evaluate(t, y[:n], y[n:2 * n], y[2 * n:])
        if limit is not None:
            tau = np.clip(tau, -limit, limit)
        return tau, xi_dot

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        counter[0] += 1
        if held["tau"] is None:
            tau, xi_dot = law(t, y)
        else:
            tau, xi_dot = held["tau"], held["xi_dot"]
        dy = np.empty_like(y)
        dy[:n] = y[n:2 * n]
        dy[n:2 * n] = plant.forward_dynamics(y[:n], y[n:2 * n], tau)
        dy[2 * n:] = xi_dot
        if report is not None:
            report(t)
        return dy

    t_out = np.linspace(0.0, s.t_final, int(round(s.t_final * s.output_rate)) + 1)
    Y = np.full((t_out.size, y0.size), np.nan)
    TAU = np.full((t_out.size, plant.m), np.nan)
    bound = s.max_state_norm
    start = time.perf_counter()
    sample = None if s.control_rate is None else 1.0 / s.control_rate

    def diverging(y: np.ndarray) -> str:
        if not np.all(np.isfinite(y)):
            return "non-finite state"
        if np.linalg.norm(y[:2 * n]) > bound:
            return f"state norm beyond {bound:g}"
        return ""

    segments = ([(0.0, s.t_final)] if sample is None else
                [(i * sample, min((i + 1) * sample, s.t_final))
                 for i in range(int(math.ceil(s.t_final / sample - 1e-9)))])
    y = y0
    j = 0  # next output index
    reason, t_stop = "", None
    for (ta, tb) in segments:
        if sample is not None:
            held["tau"], held["xi_dot"] = law(ta, y)
        y, j, reason, t_stop = _integrate(rhs, ta, tb, y, s, t_out, Y, j, diverging)
        if sample is not None:
            TAU[(t_out >= ta - 1e-12) & (t_out < tb - 1e-12)] = held["tau"]
        if reason:
            break
    if sample is not None and not reason:
        TAU[-1] = held["tau"]
    wall = time.perf_counter() - start
    filled = j
    if sample is None:
        held["tau"] = None
        for i in range(filled):
            TAU[i] = law(t_out[i], Y[i])[0]
    result_t = t_out[:filled]
    return SimulationResult(controller.name, tuple(plant.names), result_t, Y[:filled, :n].copy(),
                            Y[:filled, n:2 * n].copy(), Y[:filled, 2 * n:].copy(), TAU[:filled].copy(),
                            bool(reason), t_stop, wall, counter[0], reason, s)


def _integrate(rhs, ta, tb, y, s: SimulationSettings, t_out, Y, j, diverging):
    """Integrate from ta to tb, storing outputs t_out[j:] that fall in (ta, tb]."""
    if j < t_out.size and t_out[j] <= ta + 1e-12:
        Y[j] = y
        j += 1
    if s.integrator == "rk4":
        steps = max(1, int(math.ceil((tb - ta) / s.dt - 1e-9)))
        h = (tb - ta) / steps
        t = ta
        for _ in range(steps):
            k1 = rhs(t, y)
            k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
            k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
            k4 = rhs(t + h, y + h * k3)
            y_new = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            t_new = t + h
            reason = diverging(y_new)
            if reason:
                return y_new, j, reason, t_new
            f1 = None
            while j < t_out.size and t_out[j] <= t_new + 1e-12:
                # cubic Hermite interpolation between the step ends
                th = (t_out[j] - t) / h
                f1 = rhs(t_new, y_new) if f1 is None else f1
                Y[j] = ((1 + 2 * th) * (1 - th) ** 2 * y + th * (1 - th) ** 2 * h * k1
                        + th * th * (3 - 2 * th) * y_new + th * th * (th - 1) * h * f1)
                j += 1
            t, y = t_new, y_new
        return y, j, "", None
    solver = _ADAPTIVE[s.integrator](rhs, ta, y, tb, rtol=s.rtol, atol=s.atol,
                                     max_step=min(s.max_step, tb - ta))
    largest = 0.0
    while solver.status == "running":
        msg = solver.step()
        largest = max(largest, solver.step_size or 0.0)
        reason = "" if msg is None else f"integrator failed: {msg}"
        if not reason:
            reason = diverging(solver.y)
        if (not reason and solver.status == "running" and solver.step_size < s.min_step
                and solver.step_size < 1e-6 * largest):
            reason = f"integrator step collapsed below {s.min_step:g} s"
        if reason:
            return solver.y, j, reason, solver.t
        if j < t_out.size and t_out[j] <= solver.t + 1e-12:
            dense = solver.dense_output()
            while j < t_out.size and t_out[j] <= solver.t + 1e-12:
                Y[j] = dense(t_out[j])
                j += 1
    if solver.status == "failed":
        return solver.y, j, "integrator failed", solver.t
    return solver.y, j, "", None
