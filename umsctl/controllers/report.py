"""Controllers as a schema and their designs as data: gain tables, design dicts, sample-rate rule.

* :data:`GAIN_DOCS`: per controller type, the unit and meaning of each gain key; the keys
  themselves (and their defaults) come from the factories' signatures
  (:func:`gain_table`), so the list printed by ``umsctl gains TYPE`` cannot drift from the code.
* eigenvalues as JSON (``[re, im]`` pairs): :func:`umsctl.controllers.spectra.complex_list`.
* :func:`sample_rate_warning`: the rule for digital control (:data:`SAMPLE_RULE`).
"""

from __future__ import annotations

import inspect

import numpy as np

#: Gain keys whose value is a word (a scenario gives them as strings, not numbers).
WORD_GAINS = frozenset({"method", "sign"})
#: Gain keys whose value is true or false.
SWITCH_GAINS = frozenset({"discrete"})

#: |lambda| T_s above which a continuous-time pole is not represented by sampling at T_s.
SAMPLE_RULE = 0.5

_BACKSTEPPING = {
    "K": ("(n_x, n_s), dimensionless on angles", "gain of Eq. 9; a scalar for one external and one shape variable",
          "designed"),
    "k": ("dimensionless", "diagonal K_ij = k delta_ij instead of the design", "not used"),
    "T": ("s", "time constant of the output e1 + T (e2 - g e4) that K multiplies (1: the paper's e1 + e2)",
          "designed with K; 1 when K or k is given"),
    "c1": ("1/s", "gain of Eq. 12", "designed"),
    "c2": ("1/s", "gain of Eq. 19", "designed"),
    "lam": ("1/s^2", "integral gain lambda (key 'lambda' or 'lam')", "designed"),
    "external": ("coordinate names", "external variables q_x", "the actuated coordinates"),
    "design_point": ("rad or m, (n,)", "configuration of the design", "the reference at t = 0"),
    "method": ("'auto' or 'abscissa'", "how the gains not given are chosen (docs/controllers-backstepping.md)"),
    "margin": ("dimensionless", "margin on sigma_min(I - K b0) of the K design (b0: b at rest)",
               "auto: 1, 0.7, 0.5, 0.3, 0.2, 0.1 tried; abscissa: 0.5"),
    "max_gain": ("dimensionless", "bound on each entry of the designed K"),
    "probe": ("rad or m", "shape offset of the auto design's check run when the start is the target"),
}

#: Controller type -> gain key -> (unit, description[, what a default of None means]).
GAIN_DOCS: dict[str, dict[str, tuple[str, str]]] = {
    "backstepping": _BACKSTEPPING,
    "backstepping-published": {**{key: _BACKSTEPPING[key] for key in ("k", "c1", "c2", "lam")},
                               "K": ("(2, n_s), dimensionless", "gain of Eq. 9", "diag(k, k)")},
    "lqr": {
        "Q": ("(2n,), SI: 1/rad^2, s^2/rad^2 (1/m^2, s^2/m^2)", "diagonal state weight on (q1, q1', q2, ...)",
              "unit weights"),
        "R": ("1/(N m)^2 or 1/N^2", "input weight"),
        "discrete": ("true/false", "with control_rate: design in discrete time (ZOH, DARE)"),
    },
    "pd": {
        "kp": ("(n,), N m/rad or N/m", "proportional gains per design coordinate", "required"),
        "kd": ("(n,), N m s/rad or N s/m", "derivative gains per design coordinate", "required"),
        "sign": ("'stabilising' or 'as_printed'", "'as_printed' is the positive feedback of Eq. 41"),
    },
    "smc": {
        "c": ("(2n,), unit of s per state unit", "surface weights s = c^T x_e", "required"),
        "eta": ("1/s times the unit of s", "reaching rate", "required"),
        "mu": ("unit of s", "boundary-layer width", "required"),
    },
}


def _default(p: inspect.Parameter, none: str) -> str:
    if p.default is inspect.Parameter.empty:
        return "required"
    return none if p.default is None else repr(p.default)


def gain_table(name: str) -> list[dict]:
    """One row per gain key of controller ``name``: key, default (from the factory's signature),
    unit and description (from :data:`GAIN_DOCS`)."""
    from umsctl.controllers.registry import factory, gain_names

    params = inspect.signature(factory(name)).parameters
    docs = GAIN_DOCS.get(name, {})
    rows = []
    for key in gain_names(name):
        unit, description, *none = docs.get(key, ("", ""))
        rows.append({"key": "lambda" if key == "lam" else key, "default": _default(params[key], (none or ["none"])[0]),
                     "unit": unit, "description": description})
    return rows


def gain_table_text(name: str) -> str:
    """:func:`gain_table` as a markdown table."""
    lines = [f"Gains of {name!r} (scenario [controller.gains]):", "", "| key | default | unit | meaning |",
             "|---|---|---|---|"]
    lines += [f"| {r['key']} | {r['default']} | {r['unit']} | {r['description']} |" for r in gain_table(name)]
    return "\n".join(lines)


def continuous_eigenvalues(design: dict) -> np.ndarray | None:
    """The continuous-time closed-loop eigenvalues (1/s) a design dict reports (z-dynamics and
    internal ones, or the closed loop's; a sliding mode's boundary-layer rate eta/mu); None for a
    discrete design or when there are none."""
    if design.get("sample_time"):
        return None
    found = [complex(re, im) for key in ("closed_loop_eigenvalues", "z_eigenvalues", "internal_eigenvalues")
             for re, im in (design.get(key) or [])]
    if "boundary_layer_rate" in design:
        found.append(-design["boundary_layer_rate"])
    return np.array(found) if found else None


def sample_rate_warning(label: str, eigenvalues: np.ndarray, sample_time: float | None) -> str | None:
    r"""One line if the fastest continuous closed-loop eigenvalue is beyond the sample rate.

    Rule: :math:`\max_i|\lambda_i|\,T_s >` :data:`SAMPLE_RULE` (a pole that moves by more than
    half a radian-e-fold per sample is not represented by sample-and-hold; the Nyquist limit
    :math:`\pi/T_s` is 2 pi times looser). None without a sample time or eigenvalues.
    """
    if sample_time is None or eigenvalues is None or len(eigenvalues) == 0:
        return None
    fastest = float(np.max(np.abs(np.asarray(eigenvalues, dtype=complex))))
    if fastest * sample_time <= SAMPLE_RULE:
        return None
    return (f"controller {label!r}: fastest continuous closed-loop eigenvalue |lambda| = {fastest:.4g} 1/s "
            f"with T_s = {sample_time:.4g} s gives |lambda| T_s = {fastest * sample_time:.3g} > {SAMPLE_RULE} "
            "(the sample rate cannot represent it; raise control_rate or slow the design)")


