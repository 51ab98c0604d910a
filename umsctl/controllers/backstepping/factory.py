"""The registry factory ``backstepping``: block backstepping with K, c1, c2 and lambda designed.

The partition defaults to :math:`q_x` = the actuated coordinates and :math:`q_s` = all the
others (the single-input reading for a robot with one actuator). Gains not given are designed:

``method = "auto"`` (default)
    K, c1, c2 and lambda chosen together from the plant at the target and checked along a short
    run from the start (:mod:`umsctl.controllers.backstepping.auto`; docs/controllers-backstepping.md).
``method = "abscissa"``
    the previous default: K by :func:`~umsctl.controllers.backstepping.design.design_gain`
    (margin 0.5), c1, c2, lambda from :data:`ABSCISSA_GAINS` (tuned for the SFLFJM: on a plant
    with g != 0 they escape, docs/robots.md).

A gain given is kept, whatever the method.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from umsctl.controllers.backstepping import auto
from umsctl.controllers.backstepping.design import design_gain, internal_dynamics, rest_loop_gain
from umsctl.controllers.backstepping.law import BlockBackstepping, diagonal_gain
from umsctl.controllers.gains import positive_gain
from umsctl.exceptions import ParameterError
from umsctl.plant.base import Plant
from umsctl.plant.linearization import linearize
from umsctl.trajectories.base import Reference, Regulation
from umsctl.ums.form import UMSForm

#: c1, c2 (1/s) and lam (1/s^2) of ``method = "abscissa"`` (the SFLFJM's; the paper preset's).
ABSCISSA_GAINS = {"c1": 300.0, "c2": 5.0, "lam": 0.3}
#: Design methods of the ``backstepping`` factory.
METHODS = ("auto", "abscissa")
#: Default margin of ``method = "abscissa"`` on sigma_min(I - K b0).
ABSCISSA_MARGIN = 0.5


def gain_matrix(K, n_x: int, n_s: int | None = None) -> np.ndarray:
    """K as a float array; a flat list (or a scalar) is one row when there is one external variable."""
    K = np.array(K, dtype=float)
    if K.ndim == 0 and (n_s is None or n_s == 1):
        K = K.reshape(1, 1) if n_x == 1 else K
    return K.reshape(1, -1) if K.ndim <= 1 and n_x == 1 else K


def _hold_torque(design: Plant, q: np.ndarray) -> np.ndarray:
    """Least-squares torque (m,) holding q at rest (N m or N), for the open-loop linearisation."""
    h0 = design.nonlinear_effects(q, np.zeros(design.n))
    return np.linalg.lstsq(design.B, h0, rcond=None)[0]


def make_backstepping(design: Plant, reference: Reference, *, K=None, k: float | None = None,
                      T: float | None = None, c1: float | None = None, c2: float | None = None, lam: float | None = None,
                      external: Sequence[str] | None = None, design_point: Sequence[float] | None = None,
                      method: str = "auto", margin: float | None = None, max_gain: float = 20.0,
                      probe: float = 0.1, context=None) -> BlockBackstepping:
    """Block backstepping (``backstepping``) in the coordinates of ``design``.

    Parameters
    ----------
    design : Plant
        The plant in the design coordinates (the integrated plant, or a TransformedPlant over it).
    reference : Reference
        In the design coordinates.
    K : array_like, optional
        Gain (n_x, n_s); a scalar for one external and one shape variable. Default designed.
    k : float, optional
        Use the diagonal :math:`K_{ij} = k\\,\\delta_{ij}` instead of the design.
    T : float, optional
        Time constant (s) of the output :math:`e_1 + T(e_2 - ge_4)` that K multiplies (reading R9
        of :mod:`~umsctl.controllers.backstepping.law`). Default: designed with K by
        :func:`~umsctl.controllers.backstepping.design.design_gain`; 1 s (the paper's law) when K
        or k is given.
    c1, c2 : float, optional
        Positive gains of Eq. 12 and 19, 1/s; default designed.
    lam : float, optional
        Positive integral gain lambda, 1/s^2; default designed.
    external : sequence of str, optional
        External variables; default the actuated coordinates.
    design_point : sequence of float, optional
        Configuration (design coordinates) at which the design linearises; default the
        reference at t = 0.
    method : {"auto", "abscissa"}
        How the gains not given are chosen (module doc).
    margin : float, optional
        Margin on sigma_min(I - K g0) of the K design (dimensionless); "auto" tries
        :data:`~umsctl.controllers.backstepping.auto.MARGINS` when not given, "abscissa" uses 0.5.
    max_gain : float
        Bound on each entry of the designed K.
    probe : float
        Offset (rad) of every angular shape coordinate from the target for the check run of
        "auto" when no start state is known (or it is the target); shape coordinates in m
        (modal amplitudes, prismatic joints) start on the target, since their scale is the
        robot's own (a 0.1 m modal amplitude would bend a 0.3 m link double).
    context : DesignContext, optional
        What the run knows (its start state); passed by the registry, not a gain.

    Returns
    -------
    BlockBackstepping
        With ``gain_design`` (a :class:`~umsctl.controllers.backstepping.GainDesign` or None) and
        ``design_record`` (how the gains were chosen).

    Raises
    ------
    ParameterError
        Bad gains or options; no admissible K; no candidate passes the check run of "auto".
    """
    if method not in METHODS:
        raise ParameterError(f"backstepping method must be one of {', '.join(METHODS)}, got {method!r}")
    form = UMSForm(design, external)
    given = {"c1": c1, "c2": c2, "lam": lam}
    for key, value in given.items():
        if value is not None:
            positive_gain(key, value)
    point = reference.derivatives(0.0)[0] if design_point is None else np.asarray(design_point, dtype=float)
    if point.shape != (design.n,):
        raise ParameterError(f"design_point must have {design.n} values ({', '.join(design.names)}), "
                             f"got {point.tolist()}")
    if T is not None:
        T = positive_gain("T", T)
    # K candidates: (K, T, GainDesign or None, margin)
    if K is not None:
        Ks = [(gain_matrix(K, form.n_x, form.n_s), 1.0 if T is None else T, None, None)]
    elif k is not None:
        Ks = [(diagonal_gain(form.n_x, form.n_s, float(k)), 1.0 if T is None else T, None, None)]
    else:
        margins = ([ABSCISSA_MARGIN if margin is None else margin] if method == "abscissa" or margin is not None
                   else list(auto.MARGINS))
        Ks, error = [], None
        if not (np.any(rest_loop_gain(form, point, 1.0)) or np.any(rest_loop_gain(form, point, 2.0))):
            margins = margins[:1]                       # b0 = 0 for every T: sigma_min(I - K b0) = 1, no margin binds
        for m in margins:
            try:
                gd = design_gain(form, point, T=T, max_gain=max_gain, margin=m)
            except ParameterError as exc:
                error = exc
                continue
            if not any(np.array_equal(gd.K, other) and gd.T == t for other, t, _, _ in Ks):
                Ks.append((gd.K, gd.T, gd, m))
        if not Ks:
            raise error
    # z-gain candidates: (c1, c2, lam, omega)
    ladder, horizon = [], None
    if method == "auto":
        lin = linearize(design, point, None, _hold_torque(design, point))
        ladder, horizon = auto.omega_ladder(np.linalg.eigvals(lin.A))
    if method == "abscissa" or all(v is not None for v in given.values()):
        zs = [tuple(ABSCISSA_GAINS[key] if v is None else float(v) for key, v in given.items()) + (None,)]
    else:
        zs = []
        for w in ladder:
            designed = auto.z_gains(w)
            zs.append(tuple(float(v) if v is not None else d for v, d in zip(given.values(), designed)) + (w,))

    def build(Kc, Tc, zc):
        return BlockBackstepping(design, reference, external=external, K=Kc, T=Tc, c1=zc[0], c2=zc[1], lam=zc[2],
                                 name="backstepping")

    if len(Ks) * len(zs) == 1:
        (Kc, Tc, gd, m), zc = Ks[0], zs[0]
        controller = build(Kc, Tc, zc)
        controller.gain_design = gd
        controller.design_record = {"method": method, "margin": m, "omega": zc[3], "checked": []}
        return controller
    cands = []
    for Kc, Tc, gd, m in Ks:
        abscissa = gd.abscissa if gd is not None else float(np.max(np.linalg.eigvals(
            internal_dynamics(form, point, Kc, Tc)).real))
        for zc in zs:
            cands.append((auto.linear_rate(abscissa, *zc[:3]), -1.0 if m is None else m, Kc, Tc, gd, zc))
    cands.sort(key=lambda c: (c[0], c[1]), reverse=True)
    start = _start_state(design, form, reference, point, probe, context)
    tried = []
    for rate, m, Kc, Tc, gd, zc in cands:
        if rate <= 0.0:
            continue
        controller = build(Kc, Tc, zc)
        T_h = min(auto.check_horizon(horizon, rate), getattr(reference, "t_final", np.inf))
        verdict = auto.check_run(controller, start, T_h)
        tried.append({"margin": None if m < 0 else m, "omega": zc[3], "c1": zc[0], "c2": zc[1], "lambda": zc[2],
                      "K": np.asarray(Kc).tolist(), "T": Tc, "linear_rate": rate, "horizon": T_h, **verdict})
        if verdict["passed"]:
            controller.gain_design = gd
            controller.design_record = {"method": method, "margin": None if m < 0 else m, "omega": zc[3],
                                        "check_horizon": T_h, "check_start": start.tolist(),
                                        "linear_rate": rate, "checked": tried}
            return controller
    raise ParameterError(f"no backstepping design passed the check run from {start.tolist()} "
                         f"({len(tried)} candidates: margins {sorted({t['margin'] for t in tried if t['margin']})}, "
                         f"z-rates {sorted({round(t['omega'], 3) for t in tried if t['omega']})} 1/s): give the gains")


def _start_state(design: Plant, form: UMSForm, reference: Reference, point: np.ndarray, probe: float, context) -> np.ndarray:
    """The check run's start (2n,) in design coordinates, interleaved: the context's start
    unless it is missing or, for regulation, on the target; else the target with every angular
    shape coordinate offset by ``probe`` (rad)."""
    start = None if context is None else context.initial_state
    target = np.column_stack([point, np.zeros(design.n)]).ravel()
    if start is None or (isinstance(reference, Regulation) and np.allclose(start, target)):
        start = target.copy()
        angular = [i for i in form.is_ if design.units[i] == "rad"]
        start[2 * np.asarray(angular, dtype=int)] += positive_gain("probe", probe)
    return np.asarray(start, dtype=float)
