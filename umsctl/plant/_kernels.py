r"""Compiled (numba) kernels of the plant's forward dynamics: the glue around ``pin.aba``.

At 2-4 degrees of freedom numpy's per-call overhead (0.3-1 us per small operation) costs more
than Pinocchio's algorithms, so the small loops that turn (q, v, tau) into the rigid forces, the
modal Schur complement and the modal accelerations are compiled with numba (a well-kept JIT
compiler; ``cache=True`` keeps the machine code between runs, and where no writable cache
directory exists, e.g. a user without a home, the kernels are compiled without a cache instead
of failing at import). The formulas are those of
:class:`umsctl.plant.modal_layer.FlexibleLinkLayer` in the eliminated form documented in
:mod:`umsctl.plant.pinocchio_plant`; the tests compare the result with ``solve(M, B tau - h)``.

All constants travel in two flat arrays (few arguments keep numba's dispatch cheap), built by
:func:`pack`:

``ints``
    ``[n_inputs, n_springs, n_layers, nr, input rows..., input cols..., spring i..., spring j...,
    then per layer: it, d0, N, offset of R, offset of E_s, offset of Md_inv_c, offset of scratch,
    offset of -E C_delta (-1 where the layer has no modal damping)]``
``floats``
    ``[spring k..., spring rest..., base armature (nr)..., joint damping (nr)..., joint
    friction (nr)..., friction velocity scale, then per layer: c^T Md^-1 c, gx, gy,
    R (3N + 3, N) row-major, E_s (N + 1), Md^-1 c (N), -E C_delta (N + 1, N) row-major]``

The joint dissipation (viscous damping and smoothed Coulomb friction, see :func:`dissipation`)
is written once, here, for the compiled kernels and for the plant's Python paths alike.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_HEAD = 4  # n_inputs, n_springs, n_layers, nr
_PER_LAYER = 9  # ints per layer


def _jit(function=None, *, inline: bool = False, **options):
    """``numba.njit(cache=True)``, or without the cache when numba finds no writable cache
    directory ("cannot cache function ...: no locator available", a RuntimeError).

    ``inline=True`` (``@_jit(inline=True)``) also inlines the function into its compiled callers
    (numba's ``inline="always"``), so that small kernels cost no call. Called from Python it is an
    ordinary compiled function. Other keywords go to ``numba.njit`` (the compiled closed loop
    uses ``_nrt=False``: no reference counting of the arrays passed to the inlined calls)."""
    if function is None:
        return lambda f: _jit(f, inline=inline, **options)
    if inline:
        options["inline"] = "always"
    try:
        return numba.njit(cache=True, **options)(function)
    except RuntimeError:
        return numba.njit(**options)(function)


@_jit(inline=True)
def dissipation(v, damping, friction, velocity_scale):
    r"""Dissipative force of one joint on the left-hand side (in h) and its velocity derivative.

    .. math:: f(v) = d\,v + F\tanh(v / v_s), \qquad
              \frac{\partial f}{\partial v} = d + \frac{F}{v_s}\bigl(1 - \tanh^2(v / v_s)\bigr)

    Parameters
    ----------
    v : float
        Joint velocity, rad/s or m/s.
    damping : float
        Viscous coefficient d >= 0 (URDF ``<dynamics damping>``), N m s/rad or N s/m.
    friction : float
        Coulomb friction level F >= 0 (URDF ``<dynamics friction>``), N m or N.
    velocity_scale : float
        :math:`v_s > 0`, rad/s or m/s: the friction force reaches 76 % of F at :math:`|v| = v_s`
        and acts as a viscous damper of slope :math:`F / v_s` about rest.

    Returns
    -------
    force : float
        f(v), N m or N.
    slope : float
        df/dv, N m s/rad or N s/m.
    """
    if friction == 0.0:   # the same values (F tanh = +-0 adds nothing), without the tanh
        return damping * v + 0.0, damping + 0.0
    t = math.tanh(v / velocity_scale)
    return damping * v + friction * t, damping + friction / velocity_scale * (1.0 - t * t)


@_jit
def joint_dissipation(v, damping, friction, velocity_scale, force_out, slope_out):
    """:func:`dissipation` of every joint: v, damping, friction, outputs all shape (nr,)."""
    for i in range(damping.size):
        force_out[i], slope_out[i] = dissipation(v[i], damping[i], friction[i], velocity_scale)


def pack(nr: int, inputs, springs, base_armature: np.ndarray, layers, damping: np.ndarray,
         friction: np.ndarray, velocity_scale: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Flat (ints, floats) for the kernels and the scratch length (sum of 4 N + 4 over layers:
    each layer's :math:`-E h_\\delta` (N + 1), then its products R delta (3 N + 3)).

    Parameters
    ----------
    nr : int
        Number of rigid coordinates.
    inputs : list of (row, col)
        Actuated coordinate index and input index.
    springs : list of (i, j, k, rest)
        Spring between coordinates i and j (j < 0: to the ground), stiffness k, rest value.
    base_armature : numpy.ndarray, shape (nr,)
    layers : list of FlexibleLinkLayer
    damping, friction : numpy.ndarray, shape (nr,)
        Joint viscous damping (N m s/rad or N s/m) and Coulomb friction (N m or N).
    velocity_scale : float
        The friction's velocity scale :math:`v_s` (rad/s or m/s), see :func:`dissipation`.
    """
    ints = [len(inputs), len(springs), len(layers), nr]
    ints += [r for r, _ in inputs] + [c for _, c in inputs]
    ints += [i for i, _, _, _ in springs] + [j for _, j, _, _ in springs]
    floats = [k for _, _, k, _ in springs] + [r for _, _, _, r in springs] + list(base_armature)
    floats += list(damping) + list(friction) + [velocity_scale]
    scratch = 0
    per_layer = []
    for layer in layers:
        N = layer.n_modes
        head = len(floats)
        floats += [layer.c_Md_inv_c, layer.gx, layer.gy]
        r_off = len(floats)
        floats += list(np.ascontiguousarray(layer.R).ravel())
        e_off = len(floats)
        floats += list(layer.E_s)
        m_off = len(floats)
        floats += list(layer.Md_inv_c)
        c_off = len(floats)
        damping = np.ascontiguousarray(-np.vstack([layer.Md_inv_c, layer.Md_inv]) @ layer.Cd)
        floats += list(damping.ravel())
        if not np.any(damping):
            c_off = -1   # no modal damping: prepare skips the (N + 1) x N product
        per_layer += [layer.it, layer.sd.start, N, head, r_off, e_off, m_off, scratch, c_off]
        scratch += 4 * N + 4
    return np.array(ints + per_layer, dtype=np.int64), np.array(floats, dtype=float), scratch


@_jit(inline=True)
def add_inputs(tau, ints, f_out):
    """The inputs' forces ``B_r tau`` added to the rigid forces f_out (nr,)."""
    n_in = ints[0]
    for c in range(n_in):
        f_out[ints[_HEAD + c]] += tau[ints[_HEAD + n_in + c]]


@_jit(inline=True)
def prepare(q, v, tau, ints, floats, f_out, armature_out, scratch):
    """Rigid forces ``B_r tau - K_s(q - q0) - f_dissipation(v)`` plus each layer's Schur
    complement into ``f_out`` (nr,), the armature with each layer's extra inertia into
    ``armature_out`` (nr,), and each layer's :math:`-E h_\\delta` into ``scratch``."""
    n_in, n_sp, n_lay, nr = ints[0], ints[1], ints[2], ints[3]
    p = _HEAD
    d_off = 2 * n_sp + nr
    v_scale = floats[d_off + 2 * nr]
    for i in range(nr):
        armature_out[i] = floats[2 * n_sp + i]
        f_out[i] = -dissipation(v[i], floats[d_off + i], floats[d_off + nr + i], v_scale)[0]
    for s in range(n_sp):
        i, j = ints[p + 2 * n_in + s], ints[p + 2 * n_in + n_sp + s]
        x = floats[s] * (q[i] - (q[j] if j >= 0 else 0.0) - floats[n_sp + s])
        f_out[i] -= x
        if j >= 0:
            f_out[j] += x
    add_inputs(tau, ints, f_out)
    base = p + 2 * n_in + 2 * n_sp
    for L in range(n_lay):
        o = base + _PER_LAYER * L
        it, d0, N, head = ints[o], ints[o + 1], ints[o + 2], ints[o + 3]
        r_off, e_off, s_off, c_off = ints[o + 4], ints[o + 5], ints[o + 7], ints[o + 8]
        rows = 3 * N + 3
        y = s_off + N + 1   # R delta into scratch[y:y + rows] (no allocation per call)
        for r in range(rows):
            acc = 0.0
            for k in range(N):
                acc += floats[r_off + r * N + k] * q[d0 + k]
            scratch[y + r] = acc
        w = v[it]
        h_theta = 0.0
        dWd = 0.0
        for k in range(N):
            h_theta += scratch[y + k] * v[d0 + k]
            dWd += scratch[y + k] * q[d0 + k]
        h_theta *= 2.0 * w
        gx, gy = floats[head + 1], floats[head + 2]
        a = 0.0                                          # a(theta)
        if gx != 0.0 or gy != 0.0:   # gravity in the plane of the link (else these add zeros)
            st, ct = math.sin(q[it]), math.cos(q[it])
            h_theta += (gx * ct + gy * st) * scratch[y + N]  # -a'(theta) s^T delta
            a = -gx * st + gy * ct
        for k in range(N + 1):
            damp = 0.0                                   # -E C_delta delta_dot
            if c_off >= 0:
                for j in range(N):
                    damp += floats[c_off + k * N + j] * v[d0 + j]
            scratch[s_off + k] = (scratch[y + N + 1 + k] - w * w * scratch[y + 2 * N + 2 + k]
                                  + a * floats[e_off + k] + damp)
        armature_out[it] += dWd - floats[head]
        f_out[it] += -scratch[s_off] - h_theta


@_jit(inline=True)
def finish(a_rigid, ints, floats, scratch, a_out):
    """Full accelerations: the rigid ones, then each layer's
    :math:`\\ddot\\delta = -M_\\delta^{-1}h_\\delta - M_\\delta^{-1}c\\,\\ddot\\theta`."""
    n_in, n_sp, n_lay, nr = ints[0], ints[1], ints[2], ints[3]
    for i in range(nr):
        a_out[i] = a_rigid[i]
    base = _HEAD + 2 * n_in + 2 * n_sp
    for L in range(n_lay):
        o = base + _PER_LAYER * L
        it, d0, N, m_off, s_off = ints[o], ints[o + 1], ints[o + 2], ints[o + 6], ints[o + 7]
        for k in range(N):
            a_out[d0 + k] = scratch[s_off + 1 + k] - floats[m_off + k] * a_rigid[it]
