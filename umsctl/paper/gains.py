"""The paper's gains (Section 5), as the gain preset ``"paper"`` of a scenario's controllers.

A scenario asks for them by name, ``preset = "paper"`` in a ``[[controller]]`` table
(:func:`umsctl.controllers.registry.make_controller` merges the preset under the gains the
table gives). They are for the SFLFJM with N = 2 modes in the tip coordinates; states in
Eq. 44's order :math:`(q_r, \\dot q_r, \\theta_L, \\dot\\theta_L, \\delta_1, \\dot\\delta_1, \\delta_2,
\\dot\\delta_2)`.
"""

from __future__ import annotations

import math

#: Eq. 45: the desired state x_d in Eq. 44's order (rad, rad/s; modal amplitudes in m).
PAPER_XD = (math.pi / 2, 0.0, math.pi / 4, 0.0, 0.0, 0.0, 0.0, 0.0)

#: Section 5.4's block-backstepping gains (c1, c2 in 1/s, lam in 1/s^2, k dimensionless).
PUBLISHED_BACKSTEPPING = {"c1": 300.0, "c2": 0.9, "k": 10.0, "lam": 0.3}

#: Controller type -> the paper's gains (the ``"paper"`` preset).
PAPER_GAINS: dict[str, dict] = {
    # Eq. 41, per coordinate (q_r, theta_L, delta1, delta2): N m/rad (N m/m) and N m s/rad (N m s/m).
    "pd": {"kp": [0.2, 0.16, 0.08, 0.05], "kd": [0.25, 0.20, 0.12, 0.08]},
    # Section 5.2: diag(C) on Eq. 44's state, eta (1/s times the unit of s), mu (unit of s).
    "smc": {"c": [10.0, 10.0, 1.5, 1.5, 2.0, 2.0, 2.0, 2.0], "eta": 300.0, "mu": 0.02},
    # Eq. 49: diag(Q) on Eq. 44's state and R.
    "lqr": {"Q": [1.0, 0.1, 0.5, 0.05, 100.0, 2.0, 2000.0, 20.0], "R": 0.1},
    # Section 5.4 (the single-input reading keeps c1 and lambda; c2 = 5 is the documented deviation).
    # T = 1 s: the paper's output e1 + e2 (reading R9 of umsctl.controllers.backstepping.law); K designed.
    "backstepping": {"c1": 300.0, "c2": 5.0, "lam": 0.3, "T": 1.0},
    "backstepping-published": dict(PUBLISHED_BACKSTEPPING),
}
