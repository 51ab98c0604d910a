r"""Closed-loop simulation of a plant and a controller.

The simulated state is :math:`y = (q, \dot q, \xi)`: plant coordinates, velocities and the
controller's internal states, with

.. math:: \dot q = v, \quad \dot v = M^{-1}(B\,\mathrm{sat}(\tau) - h), \quad
   (\tau, \dot\xi) = k(t, q, v, \xi).

Control is continuous (the law is evaluated wherever the integrator needs it) or digital
(sample-and-hold at ``control_rate`` Hz: tau and xi_dot are computed at the sample instants and
held; xi is integrated with the held xi_dot). Integrators: ``"auto"`` (the default, chosen by
:func:`choose_integrator`), scipy's ``"lsoda"``, ``"radau"``, ``"bdf"``, ``"rk45"`` (compiled
where the loop allows) and ``"dop853"``, and the fixed-step ``"rk4"`` and ``"etd2"`` (step
``dt``; ``etd2`` integrates the closed-loop linearisation exactly, for long runs of lightly
damped flexible modes the step need not resolve). Runs are deterministic: no randomness,
fixed tolerances.

A run stops early, and is marked diverged at that time, when the state becomes non-finite or
its norm exceeds ``max_state_norm``; the partial results are kept.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from umsctl.exceptions import ParameterError
from umsctl.plant.base import Plant
from umsctl.simulation import compiled
from umsctl.simulation.fixed_step import ETD2, RK4
from umsctl.simulation.jacobian import closed_loop_jacobian, closed_loop_spectrum

if TYPE_CHECKING:  # the controllers package loads scipy.optimize (0.4 s): not needed to import this
    from umsctl.controllers.base import Controller

#: scipy's solver class of each adaptive integrator (scipy.integrate, 0.4 s with the
#: scipy.optimize it loads, is imported by the first run, not by ``import umsctl``).
_ADAPTIVE = {"lsoda": "LSODA", "radau": "Radau", "bdf": "BDF", "rk45": "RK45", "dop853": "DOP853"}
#: Integrators given the exact closed-loop Jacobian (``jacobian=True``). LSODA is not: it
#: refreshes its Jacobian so often that its own differences were cheaper on the paper runs
#: (PD 0.20 against 0.34 s, LQR 0.11 against 0.16 s; SMC the other way, 3.3 against 2.3 s).
_WITH_JACOBIAN = ("radau", "bdf")
#: The fixed-step integrators (:mod:`umsctl.simulation.fixed_step`), step ``dt``.
FIXED_STEP = ("rk4", "etd2")
INTEGRATORS = ("auto", *_ADAPTIVE, *FIXED_STEP)

#: Two times closer than this (s) are the same instant (sample and output grids, step ends).
TIME_TOLERANCE = 1e-12
#: Relative slack when counting whole steps or samples in an interval (ceil of a ratio).
COUNT_TOLERANCE = 1e-9
#: An adaptive step below this fraction of the largest step taken so far (and below min_step) has collapsed.
STEP_COLLAPSE_RATIO = 1e-6


@dataclass(frozen=True)
class SimulationSettings:
    """How to integrate a closed loop.

    Attributes
    ----------
    t_final : float
        Duration in s, > 0.
    integrator : str
        One of ``auto`` (chosen per run by :func:`choose_integrator`), ``lsoda``, ``radau``,
        ``bdf``, ``rk45``, ``dop853`` (adaptive), ``rk4``, ``etd2`` (fixed step ``dt``).
    jacobian : bool
        Give ``radau`` and ``bdf`` the exact closed-loop Jacobian
        (:mod:`umsctl.simulation.jacobian`); False: they difference the right-hand side.
        ``lsoda`` always differences its own; ``etd2`` always uses the exact one.
    jacobian_every : int
        ``etd2`` re-linearises the closed loop every this many steps (>= 1; it stays exact on
        the linear part and of order 2 with a stale linearisation).
    compiled : bool
        Run ``rk45`` as one compiled function (:mod:`umsctl.simulation.compiled`) where the
        loop has a compiled form (PD, LQR, SMC on base-mounted rigid joints, continuous
        control); False: always the generic path (the reference the compiled one is tested
        against).
    rtol, atol : float
        Tolerances of the adaptive integrators (> 0).
    dt : float
        Step of ``rk4`` and ``etd2`` in s (> 0); also the largest step of the adaptive ones if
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
    integrator: str = "auto"
    jacobian: bool = True
    jacobian_every: int = 50
    compiled: bool = True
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
        if isinstance(self.jacobian_every, bool) or not isinstance(self.jacobian_every, int) or self.jacobian_every < 1:
            raise ParameterError(f"simulation setting jacobian_every must be an integer >= 1, got {self.jacobian_every!r}")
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


#: Constants of the ``auto`` rule (:func:`choose_integrator`, docs/simulation.md).
PERSISTENT_EFOLDS = 10.0      # a mode with |Re lambda| T below this does not decay within the run
LIGHT_DAMPING = 0.5           # damping ratio below which a decaying mode defeats BDF of order >= 3
STIFF_STEPS = 2e4             # T |lambda| of a light, decaying mode beyond which Radau pays off
STIFF_RATIO = 10.0            # ... and its |lambda| over the fastest persistent one


def choose_integrator(plant: Plant, controller: Controller, y0: np.ndarray, s: SimulationSettings) -> str:
    r"""The integrator ``auto`` stands for: ``radau``, ``rk45`` or ``lsoda``, from the closed-loop spectrum.

    The rule reads the eigenvalues :math:`\lambda` of the closed-loop Jacobian at the start
    (:func:`umsctl.simulation.jacobian.closed_loop_spectrum`, continuous control, saturation
    included) over the run's duration T:

    * a mode is *persistent* if :math:`|\mathrm{Re}\,\lambda|\,T <` ``PERSISTENT_EFOLDS`` (10):
      it does not decay within the run, so every method must resolve it for the whole run;
      :math:`\omega_p` is the largest such :math:`|\lambda|` (0 if none);
    * a decaying mode is *light* if its damping ratio :math:`-\mathrm{Re}\,\lambda/|\lambda|`
      is below ``LIGHT_DAMPING`` (0.5, about 60 deg from the negative real axis, outside the
      stability sector of BDF of order >= 4): LSODA's BDF stays stable on it only with steps
      :math:`h \lesssim 1/|\lambda|`; :math:`\omega_l` is the largest such :math:`|\lambda|`.

    ``radau`` (A- and L-stable: it steps over a decayed mode) is chosen when
    :math:`\omega_l T \ge` ``STIFF_STEPS`` (2e4, the step count beyond which Radau's cost per step,
    about 10 times LSODA's in scipy, is recovered) and :math:`\omega_l \ge` ``STIFF_RATIO``
    :math:`\cdot\,\omega_p` (the light mode is much faster than what must be resolved anyway);
    otherwise ``rk45`` where the loop has a compiled form (:mod:`umsctl.simulation.compiled`:
    an explicit step costs 6 evaluations of well under 1 us, cheaper than any Python path even
    where stability, not accuracy, limits the step), else ``lsoda`` (Adams while the loop is
    not stiff, BDF with automatic switching when it is). Sample-and-hold runs use the same
    rule. A controller whose law cannot be evaluated at the start leaves the choice to ``lsoda``.

    Parameters
    ----------
    plant : Plant
    controller : Controller
    y0 : numpy.ndarray, shape (2n + k,)
        Initial state (q, v, xi).
    s : SimulationSettings
        Its ``t_final`` and ``torque_limit`` are used.

    Returns
    -------
    str
        ``"radau"``, ``"rk45"`` or ``"lsoda"``.
    """
    return _choose(plant, controller, y0, s)[0]


def _choose(plant: Plant, controller: Controller, y0: np.ndarray,
            s: SimulationSettings) -> tuple[str, compiled.CompiledLoop | None]:
    """:func:`choose_integrator`'s choice, with the compiled loop it built for ``rk45`` (else None)."""
    try:
        lam = closed_loop_spectrum(plant, controller, 0.0, y0, s.torque_limit)
    except (np.linalg.LinAlgError, ArithmeticError, ValueError):
        return "lsoda", None
    if not np.all(np.isfinite(lam)):
        return "lsoda", None
    size = np.abs(lam)
    decay = -lam.real
    persistent = np.abs(lam.real) * s.t_final < PERSISTENT_EFOLDS
    omega_p = float(size[persistent].max(initial=0.0))
    light = ~persistent & (decay > 0) & (decay < LIGHT_DAMPING * size)
    omega_l = float(size[light].max(initial=0.0))
    if omega_l * s.t_final >= STIFF_STEPS and omega_l >= STIFF_RATIO * omega_p:
        return "radau", None
    fast = compiled.compiled_loop(plant, controller, s) if s.compiled else None
    return ("rk45", fast) if fast is not None else ("lsoda", None)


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
        ``integrator = "auto"`` is resolved here by :func:`choose_integrator`; the result's
        ``settings`` name the integrator actually used.
    progress : callable, optional
        ``progress(t)`` is called as simulated time advances (about 100 times a run).

    Returns
    -------
    SimulationResult
        ``wall_time`` counts the whole call (integration, output and torque series).
    """
    start = time.perf_counter()
    n = plant.n
    plant.check_state(np.asarray(q0, dtype=float), np.asarray(v0, dtype=float))
    y0 = np.concatenate([q0, v0, controller.initial_internal_state()]).astype(float)
    s = settings
    if s.integrator == "auto":
        name, fast = _choose(plant, controller, y0, s)  # the compiled loop is built once, here
        s = replace(s, integrator=name)
    else:
        fast = compiled.compiled_loop(plant, controller, s) if s.integrator == "rk45" and s.compiled else None
    t_out = np.linspace(0.0, s.t_final, int(round(s.t_final * s.output_rate)) + 1)
    if fast is not None:
        Y, TAU, filled, evaluations, reason, t_stop = compiled.run(fast, y0, s, t_out)
        if progress is not None:
            progress(float(t_out[filled - 1]))
        return SimulationResult(controller.name, tuple(plant.names), t_out[:filled], Y[:filled, :n].copy(),
                                Y[:filled, n:].copy(), np.zeros((filled, 0)), TAU[:filled].copy(), bool(reason),
                                t_stop, time.perf_counter() - start, evaluations, reason, s)
    loop = _Loop(plant, controller, s, progress)
    Y = np.full((t_out.size, y0.size), np.nan)
    TAU = np.full((t_out.size, plant.m), np.nan)
    sample = None if s.control_rate is None else 1.0 / s.control_rate
    segments = ([(0.0, s.t_final)] if sample is None else
                [(i * sample, min((i + 1) * sample, s.t_final))
                 for i in range(int(math.ceil(s.t_final / sample - COUNT_TOLERANCE)))])
    y = y0
    j = 0  # next output index
    reason, t_stop = "", None
    for (ta, tb) in segments:
        if sample is not None:
            loop.hold(ta, y)
            if j > 0 and t_out[j - 1] >= ta - TIME_TOLERANCE:  # the sample instant shows the new torque
                TAU[j - 1] = loop.held_tau
        j0 = j
        y, j, reason, t_stop = _integrate(loop, ta, tb, y, s, t_out, Y, j)
        if sample is None:
            for i in range(j0, j):
                TAU[i] = loop.law(t_out[i], Y[i])[0]
        else:
            TAU[j0:j] = loop.held_tau
        if reason:
            break
    filled = j
    result_t = t_out[:filled]
    wall = time.perf_counter() - start
    return SimulationResult(controller.name, tuple(plant.names), result_t, Y[:filled, :n].copy(),
                            Y[:filled, n:2 * n].copy(), Y[:filled, 2 * n:].copy(), TAU[:filled].copy(),
                            bool(reason), t_stop, wall, loop.evaluations, reason, s)


class _Loop:
    """The closed-loop right-hand side, its Jacobian and the divergence check of one run."""

    def __init__(self, plant: Plant, controller: Controller, s: SimulationSettings, progress):
        self.plant, self.controller, self.n = plant, controller, plant.n
        self.limit = s.torque_limit
        self.bound = s.max_state_norm
        self.bound2 = float(s.max_state_norm) ** 2 if s.max_state_norm < 1e150 else math.inf
        self.report = _Progress(progress, s.t_final) if progress else None
        self.evaluations = 0
        self.held_tau: np.ndarray | None = None
        self.held_xi_dot: np.ndarray | None = None
        self.stepper: ETD2 | None = None  # kept across sample-and-hold segments

    def law(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(saturated tau, xi_dot) of the controller at (t, y)."""
        n = self.n
        tau, xi_dot = self.controller.evaluate(t, y[:n], y[n:2 * n], y[2 * n:])
        if self.limit is not None:
            tau = np.clip(tau, -self.limit, self.limit)
        return tau, xi_dot

    def hold(self, t: float, y: np.ndarray) -> None:
        """Sample the law at t and hold (tau, xi_dot) until the next call."""
        self.held_tau, self.held_xi_dot = self.law(t, y)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        n = self.n
        if self.held_tau is None:
            tau, xi_dot = self.law(t, y)
        else:
            tau, xi_dot = self.held_tau, self.held_xi_dot
        dy = np.empty_like(y)
        dy[:n] = y[n:2 * n]
        dy[n:2 * n] = self.plant.forward_dynamics(y[:n], y[n:2 * n], tau)
        dy[2 * n:] = xi_dot
        if self.report is not None:
            self.report(t)
        return dy

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        return closed_loop_jacobian(self.plant, self.controller, t, y, self.limit, self.held_tau)

    def diverging(self, y: np.ndarray) -> str:
        """Why the run must stop at state y ("" if it need not): one dot product on the hot path."""
        n2 = 2 * self.n
        qv = y[:n2]
        norm2 = float(qv @ qv)
        if norm2 <= self.bound2 and norm2 != math.inf:  # False for nan and inf
            if y.size == n2 or np.all(np.isfinite(y[n2:])):
                return ""
            return "non-finite state"
        if not np.all(np.isfinite(qv)):
            return "non-finite state"
        return f"state norm beyond {self.bound:g}"


def _integrate(loop: _Loop, ta, tb, y, s: SimulationSettings, t_out, Y, j):
    """Integrate from ta to tb, storing outputs t_out[j:] that fall in (ta, tb]."""
    if j < t_out.size and t_out[j] <= ta + TIME_TOLERANCE:
        Y[j] = y
        j += 1
    rhs, diverging = loop.rhs, loop.diverging
    if s.integrator in FIXED_STEP:
        return _fixed_steps(loop, ta, tb, y, s, t_out, Y, j)
    options = {}
    if s.integrator in _WITH_JACOBIAN and s.jacobian:
        options["jac"] = loop.jacobian
    import scipy.integrate

    solver = getattr(scipy.integrate, _ADAPTIVE[s.integrator])(rhs, ta, y, tb, rtol=s.rtol, atol=s.atol,
                                     max_step=min(s.max_step, tb - ta), **options)
    largest = 0.0
    while solver.status == "running":
        msg = solver.step()
        step = solver.step_size or 0.0
        largest = max(largest, step)
        reason = "" if msg is None else f"integrator failed: {msg}"
        if not reason:
            reason = diverging(solver.y)
        if (not reason and solver.status == "running" and step < s.min_step
                and step < STEP_COLLAPSE_RATIO * largest):
            reason = f"integrator step collapsed below {s.min_step:g} s"
        if reason:
            return solver.y, j, reason, solver.t
        if j < t_out.size and t_out[j] <= solver.t + TIME_TOLERANCE:
            dense = solver.dense_output()
            k = j
            while k < t_out.size and t_out[k] <= solver.t + TIME_TOLERANCE:
                k += 1
            Y[j:k] = dense(t_out[j:k]).T
            j = k
    if solver.status == "failed":
        return solver.y, j, "integrator failed", solver.t
    return solver.y, j, "", None


def _fixed_steps(loop: _Loop, ta, tb, y, s: SimulationSettings, t_out, Y, j):
    """``rk4`` or ``etd2`` from ta to tb in equal steps of at most ``dt``; outputs by cubic Hermite
    interpolation between the step ends (F at each end is also the next step's first stage)."""
    rhs, diverging = loop.rhs, loop.diverging
    if s.integrator == "rk4":
        stepper = RK4(rhs)
    else:
        if loop.stepper is None:
            loop.stepper = ETD2(rhs, loop.jacobian, s.jacobian_every)
        stepper = loop.stepper
        if loop.held_tau is not None:
            stepper.refresh()  # a new held torque: J at the new operating point
    steps = max(1, int(math.ceil((tb - ta) / s.dt - COUNT_TOLERANCE)))
    h = (tb - ta) / steps
    t, f = ta, rhs(ta, y)
    for i in range(1, steps + 1):
        y_new = stepper.step(t, y, f, h)
        t_new = tb if i == steps else ta + i * h  # no accumulated rounding: the grid is exact
        reason = diverging(y_new)
        if reason:
            return y_new, j, reason, t_new
        f_new = rhs(t_new, y_new)
        while j < t_out.size and t_out[j] <= t_new + TIME_TOLERANCE:
            th = (t_out[j] - t) / h
            Y[j] = ((1 + 2 * th) * (1 - th) ** 2 * y + th * (1 - th) ** 2 * h * f
                    + th * th * (3 - 2 * th) * y_new + th * th * (th - 1) * h * f_new)
            j += 1
        t, y, f = t_new, y_new, f_new
    return y, j, "", None
