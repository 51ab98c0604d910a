r"""The choice of K for block backstepping: internal (zero) dynamics and their abscissa.

Theorem 2 of the paper (e -> 0) silently needs stable internal dynamics on the manifold
:math:`\chi_1 = z_1 = z_2 = 0` of Eq. 21 (reading R8 in :mod:`.law`). :func:`internal_dynamics`
linearises them at a rest point; :func:`design_gain` chooses K for them, away from the singular
set of Eq. 20, over K's entries and, with several shape variables, in modal residues
(:func:`modal_basis`, :func:`residue_seed`), where a stiff vibration mode and a slow rigid one are
on the same scale.

Dissipation: the law uses the plant's h (:mod:`.terms`), joint and modal damping included, and
the internal dynamics contain its velocity derivative (:math:`F_v` below), so nothing here
assumes an undamped plant. Damping can decide stability: on the Pendubot the shipped 0.05
N m s/rad on the shape joint moves the fast internal eigenvalue of K = -0.7 from -172 to
+2.6 1/s and leaves no stabilising K in |K| <= 20 (docs/robots.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from umsctl import cache
from umsctl.exceptions import ParameterError
from umsctl.ums.form import UMSForm

#: Relative size of f at a design point above which it is not a rest point of the shape dynamics.
REST_TOLERANCE = 1e-6


def internal_dynamics(form: UMSForm, q_eq: np.ndarray, K: np.ndarray, T: float = 1.0) -> np.ndarray:
    r"""Linearised internal dynamics of the closed loop at a rest point, shape (2 n_s, 2 n_s).

    On the invariant manifold :math:`\chi_1 = z_1 = z_2 = 0` of Eq. 21 the errors obey
    (regulation at :math:`q^\star` with :math:`f(q^\star, 0) = 0`, linearised with
    :math:`F_q = \partial f/\partial q`, :math:`F_v = \partial f/\partial\dot q`,
    :math:`g_0 = g(q^\star)`; D(g) e_4 is second order; T the output's time constant,
    :math:`y = e_1 + T(e_2 - g e_4)`, T = 1 the paper's law):

    .. math::
       e_3 = K(e_1 + Te_2 - Tg_0e_4), \quad
       e_4 = K\,\big(e_2 + T(F_{qx}e_3 + F_{qs}e_1 + F_{vx}e_4 + F_{vs}e_2)\big),
       \quad \dot e_1 = e_2, \quad \dot e_2 = F_q\,\delta q + F_v\,\delta\dot q + g_0\dot e_4 .

    The first two give :math:`(e_3, e_4) = L\,(e_1, e_2)`; the last is solved for
    :math:`\dot e_2`. The result is the matrix of :math:`(\dot e_1, \dot e_2)`.

    Parameters
    ----------
    form : UMSForm
    q_eq : numpy.ndarray, shape (n,)
        Rest point in the form's coordinates.
    K : numpy.ndarray, shape (n_x, n_s)
    T : float
        Time constant of the output (s), positive.

    Raises
    ------
    ParameterError
        q_eq is not a rest point of the shape dynamics
        (:math:`|f| >` :data:`REST_TOLERANCE` :math:`(1 + \max|F_q|)`, :math:`F_q` in 1/s^2).
    """
    return _InternalLinearisation(form, q_eq).matrix(np.asarray(K, dtype=float), float(T))


class _InternalLinearisation:
    """The derivatives of f at a rest point, computed once for many K (see :func:`internal_dynamics`)."""

    def __init__(self, form: UMSForm, q_eq: np.ndarray):
        plant, ix, is_ = form.plant, form.ix, form.is_
        q_eq = np.asarray(q_eq, dtype=float)
        zero = np.zeros(plant.n)
        f, self.g0 = form.drift(q_eq, zero)
        M = plant.mass_matrix(q_eq)
        dhq, dhv = plant.nonlinear_effects_derivatives(q_eq, zero)
        Mss = M[np.ix_(is_, is_)]
        Fq = -np.linalg.solve(Mss, dhq[is_])
        Fv = -np.linalg.solve(Mss, dhv[is_])
        if np.max(np.abs(f)) > REST_TOLERANCE * (1.0 + np.max(np.abs(Fq))):
            raise ParameterError(f"q = {q_eq.tolist()} is not a rest point of the shape dynamics: "
                                 f"f = {f.tolist()} (Eq. 6 fails for regulation); the internal dynamics "
                                 "are linearised at rest: give K, or a design point at rest")
        self.Fqx, self.Fqs, self.Fvx, self.Fvs = Fq[:, ix], Fq[:, is_], Fv[:, ix], Fv[:, is_]
        self.nx, self.ns = form.n_x, form.n_s
        self._Is = np.eye(self.ns)
        #: d b0 / dT: at rest b = g0 + T (F_vx + F_vs g0) (the damping's share of Omega_dot's u-term).
        self.db0 = self.Fvx + self.Fvs @ self.g0
        ns = self.ns
        shape_block = np.block([[np.zeros((ns, ns)), np.eye(ns)], [self.Fqs, self.Fvs]])
        #: Fastest open-loop time scale of the shape dynamics, max |lambda| (1/s).
        self.rho = float(np.max(np.abs(np.linalg.eigvals(shape_block))))

    def b0(self, T: float) -> np.ndarray:
        """b of :math:`\\dot\\Omega = a + bu` at rest, (n_s, n_x): :math:`g_0 + T(F_{vx} + F_{vs}g_0)`."""
        return self.g0 + T * self.db0

    def matrix(self, K: np.ndarray, T: float = 1.0) -> np.ndarray:
        nx, ns, g0 = self.nx, self.ns, self.g0
        if K.shape != (nx, ns):
            raise ParameterError(f"K must be {nx} x {ns}, got shape {K.shape}")
        KT = T * K
        lhs = np.zeros((2 * nx, 2 * nx))                  # [[I, KT g0], [-KT F_qx, I - KT F_vx]]
        lhs[:nx, nx:] = KT @ g0
        lhs[nx:, :nx] = -(KT @ self.Fqx)
        lhs[nx:, nx:] = -(KT @ self.Fvx)
        lhs[range(2 * nx), range(2 * nx)] += 1.0
        rhs = np.empty((2 * nx, 2 * ns))                  # [[K, KT], [KT F_qs, K (I + T F_vs)]]
        rhs[:nx, :ns], rhs[:nx, ns:] = K, KT
        rhs[nx:, :ns] = KT @ self.Fqs
        rhs[nx:, ns:] = K @ (self._Is + T * self.Fvs)
        L = np.linalg.solve(lhs, rhs)
        L3, L4 = L[:nx], L[nx:]
        N = np.hstack([self.Fqs, self.Fvs]) + self.Fqx @ L3 + self.Fvx @ L4
        N[:, ns:] += g0 @ L4[:, :ns]
        row = np.linalg.solve(self._Is - g0 @ L4[:, ns:], N)
        out = np.zeros((2 * ns, 2 * ns))
        out[:ns, ns:] = self._Is
        out[ns:] = row
        return out


@dataclass(frozen=True)
class GainDesign:
    """Result of :func:`design_gain`.

    Attributes
    ----------
    K : numpy.ndarray, shape (n_x, n_s)
    eigenvalues : numpy.ndarray, shape (2 n_s,), complex
        Internal-dynamics eigenvalues (1/s), sorted by real part, largest first.
    abscissa : float
        Largest real part (1/s); negative (stable internal dynamics) by construction.
    margin : float
        :math:`\\sigma_{min}(I - K b_0)` at the design point, at least the requested margin
        (1 when b0 = 0).
    T : float
        The output's time constant (s), given or designed.
    """

    K: np.ndarray
    eigenvalues: np.ndarray
    abscissa: float
    margin: float
    T: float = 1.0


#: Objective of infeasible points in :func:`design_gain`: above any feasible abscissa (1/s).
_INFEASIBLE = 1e12
#: Range (s) of the output time constant T searched by :func:`design_gain` when T is not given.
T_RANGE = (0.01, 10.0)
#: Starting values of T (s) of that search: log-spaced over :data:`T_RANGE`, half a decade apart.
T_STARTS = tuple(float(t) for t in np.logspace(-2.0, 1.0, 7))


#: Internal eigenvalues are admitted up to this many times the fastest open-loop time scale of
#: the shape dynamics (:math:`|\lambda_{int}| \le` SPEED_LIMIT :math:`\max|\lambda(A_s)|`).
SPEED_LIMIT = 10.0
#: Largest condition number of the shape stiffness's eigenvectors for the search in modal residues.
MODAL_CONDITION = 1e10
#: Damping ratio the seed of the modal search gives each vibration mode.
SEED_DAMPING = 0.5


def modal_basis(lin: _InternalLinearisation) -> tuple[np.ndarray, np.ndarray] | None:
    r"""The coordinates of the search in modal residues: (W_d, lambda), or None where there are none.

    With :math:`F_{qs} = V\Lambda W` (:math:`W = V^{-1}`, rows :math:`w_i`, the shape
    stiffness's modes, real for a conservative plant at rest) the gain is written
    :math:`K = P W_d`, :math:`W_d` the rows :math:`w_i / \lVert w_i g_0\rVert`. For one external
    variable :math:`P_i\,\mathrm{sign}(w_ig_0) = (Kv_i)(w_ig_0) = r_i` is the residue of mode i in
    the transmission zeros of the output (undamped plant, :math:`F_{qx} = 0`):

    .. math:: 1 - \sum_i r_i \frac{s\,(s + T\lambda_i)}{s^2 - \lambda_i} = 0,

    the internal eigenvalues. In these coordinates a stiff vibration mode (a large
    :math:`-\lambda_i`) and a slow rigid one are searched on the same scale, which a search over
    the entries of K is not (on the flexcart the entries of :math:`F_{qs}` span 1e2 .. 1e9 1/s^2).

    None when there is one shape variable (the basis is a scaling), g0 = 0 (no residues), the
    eigenvalues are complex or the eigenvectors worse conditioned than :data:`MODAL_CONDITION`.
    A mode with :math:`\lVert w_ig_0\rVert` below 1e-9 of the largest is scaled by the largest.
    """
    if lin.ns == 1 or not np.any(lin.g0):
        return None
    lam, V = np.linalg.eig(lin.Fqs)
    if np.any(np.abs(lam.imag) > 1e-9 * (1.0 + np.abs(lam.real))) or np.linalg.cond(V) > MODAL_CONDITION:
        return None
    lam, V = lam.real, V.real
    W = np.linalg.inv(V)
    coupling = np.linalg.norm(W @ lin.g0, axis=1)
    top = float(coupling.max())
    coupling = np.where(coupling > 1e-9 * top, coupling, top)
    return W / coupling[:, None], lam


def residue_seed(lin: _InternalLinearisation, Wd: np.ndarray, lam: np.ndarray, T: float, margin: float) -> np.ndarray:
    r"""A starting point P (1, n_s) of the modal search for one external variable (:func:`modal_basis`).

    From the zero equation of :func:`modal_basis`: with :math:`n_u` modes with
    :math:`\lambda_i \ge 0` (unstable or rigid), they share :math:`\sum r_i = 2 + m` (m the
    margin), so :math:`1 - Kg_0 = -(1 + m)`: one such mode alone then has the zeros of
    :math:`s^2 + \tfrac{2+m}{1+m}T\lambda s + \tfrac{\lambda}{1+m}` (stable, the sign change a
    rigid inverted pendulum needs). A vibration mode :math:`\lambda_i = -\omega_i^2` near its
    frequency sees :math:`L(s^2 + \omega_i^2) - r_i s(s - T\omega_i^2)` with
    :math:`L = 1 - \sum r`, a damping ratio :math:`r_iT\omega_i/(2L)`: it gets
    :math:`r_i = 2\zeta L/(T\omega_i)`, :math:`\zeta` = :data:`SEED_DAMPING` (L = 1 when no mode is unstable).
    """
    rigid = lam >= 0.0
    L = -(1.0 + margin) if np.any(rigid) else 1.0
    r = np.where(rigid, (1.0 - L) / max(int(np.sum(rigid)), 1),
                 2.0 * SEED_DAMPING * L / (T * np.sqrt(np.abs(np.where(rigid, 1.0, lam)))))
    return (r * np.sign(Wd @ lin.g0[:, 0]))[None, :]


def rest_loop_gain(form: UMSForm, q_eq: np.ndarray, T: float = 1.0) -> np.ndarray:
    r""":math:`b_0`, the b of :math:`\dot\Omega = a + bu` at rest at q_eq, (n_s, n_x):
    :math:`g_0 + T(F_{vx} + F_{vs}g_0)` (:math:`g_0` without damping; Eq. 20 at rest is
    :math:`(I - Kb_0)u = \dots`)."""
    return _InternalLinearisation(form, q_eq).b0(float(T))


def design_gain(form: UMSForm, q_eq: np.ndarray, *, T: float | None = None, starts: int = 8, seed: int = 0,
                max_gain: float = 20.0, margin: float = 0.5) -> GainDesign:
    r"""Choose K (and the output's time constant T unless given) for stable, fast internal
    dynamics away from the singular set of Eq. 20.

    Procedure: :math:`\min_{K,T} \max_i \operatorname{Re}\lambda_i(A_{int}(K, T))` (a static
    output-feedback problem: K multiplies :math:`e_1 + Te_2`, so the eigenvalues cannot be
    placed at will) subject to :math:`|K_{ij}| \le` ``max_gain``, T in :data:`T_RANGE` and
    :math:`\sigma_{min}(I - K b_0) \ge` ``margin`` with :math:`b_0 = g_0 + T(F_{vx} + F_{vs}g_0)`
    (:func:`rest_loop_gain`; :math:`b_0 = g_0 = g(q^\star)` on an undamped plant). At rest
    :math:`b = b_0` in :math:`\dot\Omega = a + b u`, so the constraint keeps Eq. 20,
    :math:`(I - Kb)u = \mathrm{rhs} + Ka`, solvable with that margin at the design point; without
    it the abscissa is smallest on the singular set itself (the fast internal eigenvalue goes to
    :math:`-\infty` there), where u is unbounded.

    For a fixed T (given): Nelder-Mead over K on the abscissa with a penalty above every feasible
    value (:data:`_INFEASIBLE` plus the violation) outside the constraints, from ``starts`` seeded
    random points in :math:`[-1, 1]`, ``starts`` in the whole box and, for one external variable
    with :math:`b_0 \ne 0`, the two points on the line of :math:`b_0^T` with
    :math:`1 - K b_0 = \pm(1 + \text{margin})` (both sides of the singular set); the best feasible
    end point is kept. T not given: that search at T = 1 s (the paper's law), then Nelder-Mead
    over :math:`(K, \log_{10}T)` from each T of :data:`T_STARTS` with ``starts // 8`` random K
    in [-1, 1], as many in the box and the two points of the line at that T; the design with the
    smallest abscissa is kept (T = 1 unless another T is strictly better). A result with an
    internal eigenvalue faster than :data:`SPEED_LIMIT` times the shape dynamics' fastest
    open-loop :math:`|\lambda|` (``_InternalLinearisation.rho``) is refused: the internal dynamics
    no faster than the plant can follow (without the margin the cart-pole's optimum has one at
    -8e7 1/s). Then, where :func:`modal_basis` gives modal coordinates (several shape variables,
    g0 != 0), the same two searches over :math:`K = PW_d`, P in residue units, with that speed
    limit as a constraint, from :func:`residue_seed` (one external variable) and ``starts // 8``
    random P in [-1, 1] at T = 1 and at each T of :data:`T_STARTS` (a generator seeded with
    ``seed + 1``); it replaces the first result only if its abscissa is strictly smaller, so a
    plant with one shape variable or g0 = 0 (the SFLFJM in q_r coordinates) is designed exactly as
    before. On the flexcart the first search finds a stabilising K only at margin 0.5 (abscissa
    -0.48 1/s, a zero at -2e7 1/s, vibration zeros damped 0.2 %), the modal one at every margin
    (-5.06 1/s at margin 1). Deterministic for a given seed.

    Parameters
    ----------
    form : UMSForm
    q_eq : numpy.ndarray, shape (n,)
        Rest point in the form's coordinates (the regulation set point).
    T : float, optional
        The output's time constant (s); default designed.
    starts, seed : int
        Random starting points per box (two boxes) and the generator's seed.
    max_gain : float
        Bound on each entry of K.
    margin : float
        Smallest admissible :math:`\sigma_{min}(I - K b_0)`, dimensionless for a rotation shape
        variable and external variable (units of 1/b0 otherwise); irrelevant when b0 = 0.

    Returns
    -------
    GainDesign
        Cached in the process and on disk (:mod:`umsctl.cache`, keyed by the linearisation's
        bytes and the options): the same linearisation and options return the same result
        without a search, also in a new process.

    Raises
    ------
    ParameterError
        No (K, T) found in the box with stable internal dynamics and the margin (the message
        gives the best abscissa found under the constraints), or a non-positive bound or T, or a
        negative margin.
    """
    if not (np.isfinite(max_gain) and max_gain > 0.0) or not (np.isfinite(margin) and margin >= 0.0):
        raise ParameterError(f"design_gain needs max_gain > 0 and margin >= 0, got {max_gain!r}, {margin!r}")
    if T is not None and not (np.isfinite(T) and T > 0.0):
        raise ParameterError(f"design_gain needs a time constant T > 0 s, got {T!r}")
    nx, ns = form.n_x, form.n_s
    lin = _InternalLinearisation(form, q_eq)
    I = np.eye(nx)
    key = (nx, ns, starts, seed, float(max_gain), float(margin), "designed" if T is None else float(T),
           T_RANGE, T_STARTS, SPEED_LIMIT) + tuple(x.tobytes() for x in (lin.Fqx, lin.Fqs, lin.Fvx, lin.Fvs, lin.g0))
    if key in _DESIGNS:
        return _DESIGNS[key]
    disk_key = repr(key[:10]).encode() + b"".join(key[10:])
    cached = cache.load("design_gain", disk_key)
    if cached is not None:
        _DESIGNS[key] = _design_from_json(cached)
        return _DESIGNS[key]

    def sigma(K: np.ndarray, T: float) -> float:
        if nx == 1:
            return abs(1.0 - float(K[0] @ lin.b0(T)[:, 0]))
        return float(np.linalg.svd(I - K @ lin.b0(T), compute_uv=False)[-1])

    speed = SPEED_LIMIT * lin.rho if lin.rho > 0.0 else np.inf

    def fastest(K: np.ndarray, T: float) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(lin.matrix(K, T)))))

    def abscissa(K: np.ndarray, T: float, violation: float, limit: float = np.inf) -> float:
        violation = max(violation, float(np.max(np.abs(K))) - max_gain, margin - sigma(K, T))
        if violation > 0.0:
            return _INFEASIBLE * (1.0 + violation)
        try:
            ev = np.linalg.eigvals(lin.matrix(K, T))
        except np.linalg.LinAlgError:
            return _INFEASIBLE
        if not np.all(np.isfinite(ev)):
            return _INFEASIBLE
        top = float(np.max(np.abs(ev)))
        if top > limit:
            return _INFEASIBLE * top / limit
        return float(np.max(ev.real))

    def line(T: float) -> list[np.ndarray]:
        b0 = lin.b0(T)
        bb = float(b0.ravel() @ b0.ravel())
        if nx != 1 or bb == 0.0:
            return []
        return [s * b0.ravel() / bb for s in (-margin, 2.0 + margin)]   # 1 - K b0 = 1 + margin, -(1 + margin)

    def search(objective, x0s, n_par):
        best = None
        for x0 in x0s:
            r = minimize(objective, x0, method="Nelder-Mead",
                         options={"maxiter": 600 * n_par, "xatol": 1e-6, "fatol": 1e-6})
            if r.fun < _INFEASIBLE and (best is None or r.fun < best.fun):
                best = r
        return best

    rng = np.random.default_rng(seed)
    T_fixed = 1.0 if T is None else float(T)
    lo, hi = np.log10(T_RANGE[0]), np.log10(T_RANGE[1])
    n_rand = max(1, starts // 8)

    def passes(to_K, fixed_starts, joint_starts, limit=np.inf):
        """(best result with x = K's parameters, its T): at T_fixed from ``fixed_starts``, then
        (T not given) over (parameters, log10 T) from ``joint_starts(T0)`` at each T0 of T_STARTS;
        internal eigenvalues faster than ``limit`` (1/s) infeasible."""
        found = search(lambda x: abscissa(to_K(x), T_fixed, 0.0, limit), fixed_starts, nx * ns)
        found_T = T_fixed
        if T is None:
            def joint(x: np.ndarray) -> float:
                lt = float(x[-1])
                return abscissa(to_K(x[:-1]), 10.0 ** float(np.clip(lt, lo, hi)), max(lo - lt, lt - hi, 0.0), limit)

            x0s = [np.append(k0, np.log10(t0)) for t0 in T_STARTS for k0 in joint_starts(t0)]
            joint_best = search(joint, x0s, nx * ns + 1)
            if joint_best is not None and (found is None or joint_best.fun < found.fun):
                found, found_T = joint_best, 10.0 ** float(joint_best.x[-1])
                found.x = found.x[:-1]
        return found, found_T

    def in_K(x: np.ndarray) -> np.ndarray:
        return x.reshape(nx, ns)

    x0s = list(rng.uniform(-1.0, 1.0, (starts, nx * ns))) + list(rng.uniform(-max_gain, max_gain, (starts, nx * ns)))
    best, best_T = passes(in_K, x0s + line(T_fixed), lambda t0: (
        list(rng.uniform(-1.0, 1.0, (n_rand, nx * ns))) + list(rng.uniform(-max_gain, max_gain, (n_rand, nx * ns)))
        + line(t0)))
    too_fast = ""
    top = fastest(in_K(best.x), best_T) if best is not None else 0.0
    if top > speed:                             # internal dynamics faster than the plant: refused
        too_fast = (f" (the best of the search over K's entries, abscissa {best.fun:+.4g} 1/s at K = "
                    f"{in_K(best.x).tolist()}, T = {best_T:.4g} s, has internal eigenvalues up to "
                    f"{top:.4g} 1/s, above {SPEED_LIMIT:g} times the shape dynamics' "
                    f"fastest open-loop |lambda|, {lin.rho:.4g} 1/s)")
        best = None
    basis = modal_basis(lin)
    if basis is not None:                       # the search in modal residues (modal_basis), its own generator
        Wd, lam = basis
        modal_rng = np.random.default_rng(seed + 1)

        def modal_starts(t0: float, count: int) -> list[np.ndarray]:
            seeds = [residue_seed(lin, Wd, lam, t0, margin).ravel()] if nx == 1 else []
            return seeds + list(modal_rng.uniform(-1.0, 1.0, (count, nx * ns)))

        def in_modes(x: np.ndarray) -> np.ndarray:
            return x.reshape(nx, ns) @ Wd

        modal, modal_T = passes(in_modes, modal_starts(T_fixed, n_rand), lambda t0: modal_starts(t0, n_rand), speed)
        if modal is not None and (best is None or modal.fun < best.fun):
            best, best_T = modal, modal_T
            best.x = in_modes(best.x).ravel()
    if best is None or best.fun >= 0.0:
        where = "T = " + f"{T_fixed:g} s" if T is not None else f"T in [{T_RANGE[0]:g}, {T_RANGE[1]:g}] s"
        found = ("no point satisfies the constraints" + too_fast if best is None else
                 f"the best abscissa found is {best.fun:+.4g} 1/s at K = {best.x.reshape(nx, ns).tolist()}, "
                 f"T = {best_T:.4g} s")
        raise ParameterError(f"no K with |K_ij| <= {max_gain:g} and {where} gives stable internal dynamics with "
                             f"sigma_min(I - K b0) >= {margin:g} and no internal eigenvalue faster than "
                             f"{SPEED_LIMIT:g} max|lambda(A_s)| (g0 = {lin.g0.tolist()}): {found}; give K, "
                             "or widen max_gain or lower margin")
    K = best.x.reshape(nx, ns)
    ev = np.linalg.eigvals(lin.matrix(K, best_T))
    ev = ev[np.argsort(-ev.real)]
    K.flags.writeable = False
    ev.flags.writeable = False
    _DESIGNS[key] = GainDesign(K, ev, float(ev[0].real), sigma(K, best_T), best_T)
    cache.store("design_gain", disk_key, {"K": K.tolist(), "eig_real": ev.real.tolist(), "eig_imag": ev.imag.tolist(),
                                          "margin": _DESIGNS[key].margin, "T": best_T})
    return _DESIGNS[key]


def _design_from_json(data: dict) -> GainDesign:
    """A :class:`GainDesign` from its cached JSON form (see :mod:`umsctl.cache`)."""
    K = np.array(data["K"], dtype=float)
    ev = np.array(data["eig_real"], dtype=float) + 1j * np.array(data["eig_imag"], dtype=float)
    K.flags.writeable = False
    ev.flags.writeable = False
    return GainDesign(K, ev, float(ev[0].real), float(data["margin"]), float(data.get("T", 1.0)))


#: Results of :func:`design_gain` by linearisation and options.
_DESIGNS: dict[tuple, GainDesign] = {}
