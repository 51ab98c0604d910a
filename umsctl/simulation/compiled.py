r"""The closed loop compiled end to end (numba): plant, cheap law and DOPRI5 in one function.

From Python one right-hand-side evaluation costs 15-50 us, of which the physics is 0.2 us: the
glue dominates. For the cheap laws (PD, LQR, SMC) on plants whose rigid joints are each a
single body turning about a fixed axis on the base (the SFLFJM: rotor and link), the whole
run is one compiled call:

* **plant**: the compiled kernels of :mod:`umsctl.plant._kernels` (springs, inputs, the
  flexible layers' Schur complement and modal accelerations) with the rigid part in closed
  form: for a base-mounted revolute joint with nothing downstream, :math:`M_{ii} = I_i +`
  armature is constant and :math:`h_i = a_i\cos q_i + b_i\sin q_i` is its gravity torque
  (no velocity terms). :math:`I_i, a_i, b_i` are read from Pinocchio at build time and the
  closed form is checked against ``pin.crba``/``pin.nonLinearEffects`` at random states
  (else the loop is not compiled);
* **law**: :math:`\tau = \tau_0 - k_q^T(q - q_d) - k_v^T\dot q` (PD, LQR) or the SMC of
  :mod:`umsctl.controllers.sliding_mode` written with two forward-dynamics calls,
  :math:`c^TF = c_q^T\dot q + c_v^Ta(\tau{=}0)`, :math:`c^Tg = c_v^T(a(1) - a(0))` (exact:
  the accelerations are affine in tau), then the saturation; the right-hand side reuses
  them, :math:`a(\tau) = a(0) + \tau\,(a(1) - a(0))` (two kernel calls per evaluation, not three);
* **integrator**: scipy's RK45 (Dormand-Prince 5(4)) reproduced step for step: the same
  initial step, error norm, step-size controller and quartic dense output, so the
  trajectory is that of ``integrator = "rk45"`` on the generic path (the tests compare the
  two to 1e-9 relative).

:func:`compiled_loop` returns None when the plant, the controller or the settings are not of
this kind (sample-and-hold control, more than one input, another controller class); the
simulator then runs the generic path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from umsctl.plant import _kernels

#: Dormand-Prince 5(4) coefficients as in scipy.integrate.RK45.
_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
_A = np.array([[0, 0, 0, 0, 0], [1 / 5, 0, 0, 0, 0], [3 / 40, 9 / 40, 0, 0, 0],
               [44 / 45, -56 / 15, 32 / 9, 0, 0], [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
               [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([[1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
               [0, 0, 0, 0],
               [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
               [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
               [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
               [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
               [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])

LINEAR, SLIDING = 0, 1


@dataclass
class CompiledLoop:
    """Packed constants of one closed loop for :func:`run`."""

    ints: np.ndarray
    floats: np.ndarray
    n_scratch: int
    rigid: np.ndarray   # (3, nr): inertia about the axis, gravity cos and sin coefficients
    law: int
    gains: np.ndarray   # linear: [tau0, q_d (n), k_q (n), k_v (n)]; sliding: [eta, mu, q_d, c_q, c_v]


def _rigid_closed_form(plant) -> np.ndarray | None:
    """(3, nr) [I_i, a_i, b_i] if every rigid joint is one base-mounted revolute body, else None."""
    model = plant.model
    nr = plant.nr
    if model.njoints - 1 != nr or any(model.parents[j] != 0 for j in range(1, model.njoints)):
        return None
    if any(model.joints[j].nq != 1 or not model.joints[j].shortname().startswith("JointModelR")
           for j in range(1, model.njoints)):
        return None
    data = model.createData()
    M = pin.crba(model, data, np.zeros(nr))
    inertia = np.diag(M) - plant.base_armature
    a = pin.nonLinearEffects(model, data, np.zeros(nr), np.zeros(nr)).copy()
    b = pin.nonLinearEffects(model, data, np.full(nr, np.pi / 2), np.zeros(nr)).copy()
    rng = np.random.default_rng(0)
    for _ in range(3):   # the closed form must be exact, or the loop is not compiled
        q, v = rng.uniform(-np.pi, np.pi, nr), rng.uniform(-10.0, 10.0, nr)
        Mq = pin.crba(model, data, q)
        h = pin.nonLinearEffects(model, data, q, v)
        scale = max(1.0, float(np.max(np.abs(Mq))), float(np.max(np.abs(h))))
        if (np.max(np.abs(Mq - np.diag(inertia + plant.base_armature))) > 1e-12 * scale
                or np.max(np.abs(h - (a * np.cos(q) + b * np.sin(q)))) > 1e-12 * scale):
            return None
    return np.array([inertia, a, b])


def compiled_loop(plant, controller, settings) -> CompiledLoop | None:
    """The compiled form of this closed loop, or None if it has none (see the module docstring).

    A controller offers a compiled law by a method ``compiled_law()`` returning
    ``("linear", [tau0, q_d (n), k_q (n), k_v (n)])`` for tau = tau0 - k_q (q - q_d) - k_v v
    or ``("sliding", [eta, mu, q_d (n), c_q (n), c_v (n)])`` for the scalar-surface SMC
    (PD, LQR and SMC do); anything else runs on the generic path.
    """
    from umsctl.plant.pinocchio_plant import PinocchioPlant

    if type(plant) is not PinocchioPlant or plant.m != 1 or settings.control_rate is not None:
        return None
    offer = getattr(controller, "compiled_law", None)
    if offer is None or controller.plant is not plant:
        return None
    rigid = _rigid_closed_form(plant)
    if rigid is None:
        return None
    name, gains = offer()
    law = {"linear": LINEAR, "sliding": SLIDING}[name]
    n_scratch = plant._scratch.size
    return CompiledLoop(plant._ints, plant._floats, n_scratch, rigid, law, np.asarray(gains, dtype=float))


@_kernels._jit(inline=True)
def _rigid(q, f, arm, rigid, a_rigid):
    """The rigid accelerations into a_rigid (nr,) from the forces f and armature of prepare."""
    for i in range(f.size):
        g = 0.0   # the gravity torque (none in the horizontal plane: no trigonometry)
        if rigid[1, i] != 0.0 or rigid[2, i] != 0.0:
            g = rigid[1, i] * math.cos(q[i]) + rigid[2, i] * math.sin(q[i])
        a_rigid[i] = (f[i] - g) / (rigid[0, i] + arm[i])


@_kernels._jit(inline=True)
def _accel(q, v, tau, ints, floats, rigid, f, arm, scratch, a_rigid, a_out):
    """Accelerations into a_out (n,): the kernels with the rigid joints in closed form."""
    _kernels.prepare(q, v, tau, ints, floats, f, arm, scratch)
    _rigid(q, f, arm, rigid, a_rigid)
    _kernels.finish(a_rigid, ints, floats, scratch, a_out)


@_kernels._jit(inline=True)
def _law(q, v, limit, law, gains, ints, floats, rigid, f, arm, scratch, a_rigid, a0, a1, tau):
    """Saturated torque into tau (1,); f, arm, scratch, a_rigid are the kernels' buffers, and the
    SMC leaves a(tau = 0) in a0 and a(tau = 1) in a1."""
    n = q.size
    if law == 0:
        u = gains[0]
        for i in range(n):
            u -= gains[1 + n + i] * (q[i] - gains[1 + i]) + gains[1 + 2 * n + i] * v[i]
    else:
        eta, mu = gains[0], gains[1]
        tau[0] = 0.0
        _accel(q, v, tau, ints, floats, rigid, f, arm, scratch, a_rigid, a0)
        # a(1) from the same prepare: only the input's force changes (M, h and the layers'
        # terms do not depend on tau), so f += B 1, then the rigid solve and finish again
        tau[0] = 1.0
        _kernels.add_inputs(tau, ints, f)
        _rigid(q, f, arm, rigid, a_rigid)
        _kernels.finish(a_rigid, ints, floats, scratch, a1)
        s = 0.0
        cF = 0.0
        cg = 0.0
        for i in range(n):
            cq, cv = gains[2 + n + i], gains[2 + 2 * n + i]
            s += cq * (q[i] - gains[2 + i]) + cv * v[i]
            cF += cq * v[i] + cv * a0[i]
            cg += cv * (a1[i] - a0[i])
        sat = min(1.0, max(-1.0, s / mu))
        u = -(cF + eta * sat) / cg
    tau[0] = min(limit, max(-limit, u))


@_kernels._jit(inline=True)
def _rhs(q, v, out, row, limit, law, gains, ints, floats, rigid, f, arm, scratch, a_rigid, a0, a1, tau):
    """(q_dot, q_ddot) into out[row] (2n,). The state comes as views q, v made once per run:
    views made per call (and arrays taken from a tuple) cost reference counting at every
    evaluation."""
    n = q.size
    _law(q, v, limit, law, gains, ints, floats, rigid, f, arm, scratch, a_rigid, a0, a1, tau)
    if law == 0:
        _accel(q, v, tau, ints, floats, rigid, f, arm, scratch, a_rigid, a0)
        for i in range(n):
            out[row, n + i] = a0[i]
    else:   # the SMC law computed a(0) and a(1); the accelerations are affine in tau
        for i in range(n):
            out[row, n + i] = a0[i] + tau[0] * (a1[i] - a0[i])
    for i in range(n):
        out[row, i] = v[i]


@_kernels._jit(inline=True)
def _rms(x):
    acc = 0.0
    for i in range(x.size):
        acc += x[i] * x[i]
    return math.sqrt(acc) / math.sqrt(x.size)


@_kernels._jit(_nrt=False)
def _run(y0, t_final, rtol, atol, max_step, min_collapse, bound, limit, law, gains, ints, floats, rigid,
         work, t_out, Y, TAU, A, B, C, E, P, K, V, Q, tau):
    """scipy RK45 from 0 to t_final, outputs at t_out; returns (filled, evaluations, status, t_stop).

    status: 0 finished, 1 diverged (non-finite), 2 diverged (norm), 3 step collapsed, 4 too small step.
    K (7, N) holds the stages (K[0] is f(t, y), K[6] f(t_new, y_new)), V (6, N) the vectors
    y, stage state, y_new, scale and two temporaries, Q (N, 4) the dense output, tau (1,).

    Compiled without numba's runtime (nothing is allocated here: the buffers come from
    :func:`run`), hence without reference counting: the inlined calls would otherwise count
    the references of every array argument at every evaluation."""
    N = y0.size
    n = N // 2
    f_r, arm, scratch, a_rigid, a0, a1 = work[0], work[1], work[2], work[3], work[4], work[5]
    y, ys, y_new, scale, tmp, err = V[0], V[1], V[2], V[3], V[4], V[5]
    for i in range(N):
        y[i] = y0[i]
    yq, yv, sq, sv, nq, nv = y[:n], y[n:], ys[:n], ys[n:], y_new[:n], y_new[n:]
    f = K[0]
    evals = 0
    _rhs(yq, yv, K, 0, limit, law, gains, ints, floats, rigid, f_r, arm, scratch, a_rigid, a0, a1, tau)
    evals += 1
    # select_initial_step (order 4)
    for i in range(N):
        scale[i] = atol + abs(y[i]) * rtol
    for i in range(N):
        tmp[i] = y[i] / scale[i]
    d0 = _rms(tmp)
    for i in range(N):
        tmp[i] = f[i] / scale[i]
    d1 = _rms(tmp)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_final)
    for i in range(N):
        y_new[i] = y[i] + h0 * f[i]
    _rhs(nq, nv, K, 1, limit, law, gains, ints, floats, rigid, f_r, arm, scratch, a_rigid, a0, a1, tau)
    f1 = K[1]
    evals += 1
    for i in range(N):
        tmp[i] = (f1[i] - f[i]) / scale[i]
    d2 = _rms(tmp) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    h_abs = min(100 * h0, h1, t_final, max_step)

    j = 0
    for i in range(N):
        Y[0, i] = y[i]
    j = 1
    t = 0.0
    largest = 0.0
    while t < t_final:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        while not accepted:
            if h_abs < min_step:
                return j, evals, 4, t
            t_new = t + h_abs
            if t_new - t_final > 0:
                t_new = t_final
            h = t_new - t
            h_abs = abs(h)
            for s in range(1, 6):
                for i in range(N):
                    acc = 0.0
                    for r in range(s):
                        acc += K[r, i] * A[s, r]
                    ys[i] = y[i] + acc * h
                _rhs(sq, sv, K, s, limit, law, gains, ints, floats, rigid, f_r, arm, scratch, a_rigid, a0, a1, tau)
                evals += 1
            for i in range(N):
                acc = 0.0
                for r in range(6):
                    acc += K[r, i] * B[r]
                y_new[i] = y[i] + h * acc
            _rhs(nq, nv, K, 6, limit, law, gains, ints, floats, rigid, f_r, arm, scratch, a_rigid, a0, a1, tau)
            evals += 1
            for i in range(N):
                acc = 0.0
                for r in range(7):
                    acc += K[r, i] * E[r]
                err[i] = acc * h / (atol + max(abs(y[i]), abs(y_new[i])) * rtol)
            error_norm = _rms(err)
            if error_norm < 1:
                if error_norm == 0:
                    factor = 10.0
                else:
                    factor = min(10.0, 0.9 * error_norm ** (-1.0 / 5.0))
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= max(0.2, 0.9 * error_norm ** (-1.0 / 5.0))
                rejected = True
        # the simulator's checks after an accepted step (as in simulator._integrate)
        largest = max(largest, h)
        norm2 = 0.0
        for i in range(N):
            norm2 += y_new[i] * y_new[i]
        if not (norm2 <= bound * bound and norm2 != math.inf):
            finite = True
            for i in range(N):
                if not math.isfinite(y_new[i]):
                    finite = False
            return j, evals, 1 if not finite else 2, t_new
        if t_new < t_final and h < min_collapse and h < 1e-6 * largest:
            return j, evals, 3, t_new
        if j < t_out.size and t_out[j] <= t_new + 1e-12:
            for i in range(N):
                for c in range(4):
                    acc = 0.0
                    for r in range(7):
                        acc += K[r, i] * P[r, c]
                    Q[i, c] = acc
            while j < t_out.size and t_out[j] <= t_new + 1e-12:
                x = (t_out[j] - t) / h
                for i in range(N):
                    p = x
                    acc = 0.0
                    for c in range(4):
                        acc += Q[i, c] * p
                        p *= x
                    Y[j, i] = h * acc + y[i]
                j += 1
        t = t_new
        for i in range(N):
            y[i] = y_new[i]
            K[0, i] = K[6, i]
    return j, evals, 0, t


@_kernels._jit
def _torques(Y, filled, limit, law, gains, ints, floats, rigid, work, TAU):
    n = Y.shape[1] // 2
    tau = np.zeros(1)
    for k in range(filled):
        _law(Y[k, :n], Y[k, n:], limit, law, gains, ints, floats, rigid, work[0], work[1], work[2], work[3],
             work[4], work[5], tau)
        TAU[k, 0] = tau[0]


_REASONS = {1: "non-finite state", 2: "state norm beyond {bound:g}", 3: "integrator step collapsed below {min_step:g} s",
            4: "integrator failed: Required step size is less than spacing between numbers."}


def run(loop: CompiledLoop, y0: np.ndarray, settings, t_out: np.ndarray):
    """Integrate with the compiled loop from t = 0 to ``settings.t_final``.

    Parameters
    ----------
    loop : CompiledLoop
    y0 : numpy.ndarray, shape (2n,)
        Initial (q, v).
    settings : SimulationSettings
        rtol, atol, max_step, torque_limit, max_state_norm and min_step as on the generic path.
    t_out : numpy.ndarray, shape (T,)
        Output times in s.

    Returns
    -------
    Y : numpy.ndarray, shape (T, 2n)
    TAU : numpy.ndarray, shape (T, 1)
    filled : int
        Number of outputs stored.
    evaluations : int
    reason : str
        Why the run stopped early ("" when it did not).
    t_stop : float or None
    """
    s = settings
    N = y0.size
    n = N // 2
    nr = loop.rigid.shape[1]
    # scratch buffers of the kernels (f, armature, layer scratch, rigid accelerations) and the
    # accelerations a(tau = 0) (or a(tau)) and a(tau = 1)
    work_tuple = (np.zeros(nr), np.zeros(nr), np.zeros(loop.n_scratch), np.zeros(nr), np.zeros(n), np.zeros(n))
    Y = np.full((t_out.size, N), np.nan)
    TAU = np.full((t_out.size, 1), np.nan)
    limit = math.inf if s.torque_limit is None else float(s.torque_limit)
    filled, evals, status, t_stop = _run(np.asarray(y0, dtype=float), float(s.t_final), s.rtol, s.atol,
                                         min(s.max_step, s.t_final), s.min_step, s.max_state_norm, limit,
                                         loop.law, loop.gains, loop.ints, loop.floats, loop.rigid, work_tuple,
                                         t_out, Y, TAU, _A, _B, _C, _E, _P, np.empty((7, N)), np.empty((6, N)),
                                         np.empty((N, 4)), np.zeros(1))
    _torques(Y, filled, limit, loop.law, loop.gains, loop.ints, loop.floats, loop.rigid, work_tuple, TAU)
    reason = "" if status == 0 else _REASONS[status].format(bound=s.max_state_norm, min_step=s.min_step)
    return Y, TAU, filled, evals, reason, (None if status == 0 else t_stop)
