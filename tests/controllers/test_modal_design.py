"""The K design in modal residues (design.modal_basis, residue_seed) on the flexcart, whose
shape stiffness spans 1e2 .. 1e9 1/s^2: the zero equation it rests on, the seed's damping, and
the design it finds (against the internal dynamics computed directly, docs/controllers-backstepping.md)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from umsctl.controllers.backstepping.design import (
    SEED_DAMPING,
    SPEED_LIMIT,
    _InternalLinearisation,
    design_gain,
    internal_dynamics,
    modal_basis,
    residue_seed,
)
from umsctl.plant import load_plant
from umsctl.ums import UMSForm


def _flexcart(n_modes: int):
    form = UMSForm(load_plant("flexcart", n_modes=n_modes))
    q0 = np.zeros(form.plant.n)
    return form, q0, _InternalLinearisation(form, q0)


def _residue_zeros(lam: np.ndarray, r: np.ndarray, T: float) -> np.ndarray:
    """Roots of prod_j (s^2 - lam_j) - sum_i r_i s (s + T lam_i) prod_{j != i} (s^2 - lam_j), in
    s / sqrt(max |lam|) (scaled so that the coefficients stay representable)."""
    scale = np.sqrt(np.max(np.abs(lam)))
    mu = lam / scale ** 2
    factors = [np.array([-m, 0.0, 1.0]) for m in mu]
    poly = np.array([1.0])
    for f in factors:
        poly = P.polymul(poly, f)
    for i, m in enumerate(mu):
        term = np.array([0.0, T * scale * m, 1.0])              # s (s + T lam_i), scaled
        for j, f in enumerate(factors):
            if j != i:
                term = P.polymul(term, f)
        poly = P.polysub(poly, r[i] * term)
    return np.sort_complex(P.polyroots(poly) * scale)


@pytest.mark.parametrize("n_modes", [1, 2])
def test_internal_eigenvalues_are_the_zeros_of_the_residue_equation(n_modes):
    """Undamped, F_qx = 0 (the flexcart at the upright): the internal dynamics' eigenvalues are the
    roots of 1 - sum_i r_i s (s + T lam_i) / (s^2 - lam_i), r_i = (K v_i)(w_i g0), for any K."""
    form, q0, lin = _flexcart(n_modes)
    assert not np.any(lin.Fvs) and not np.any(lin.Fqx)
    lam, V = np.linalg.eig(lin.Fqs)
    W = np.linalg.inv(V)
    rng = np.random.default_rng(3)
    for T in (0.05, 0.3, 2.0):
        K = rng.uniform(-2.0, 2.0, (1, form.n_s))
        r = (K @ V)[0] * (W @ lin.g0[:, 0])
        ev = np.sort_complex(np.linalg.eigvals(internal_dynamics(form, q0, K, T)))
        zeros = _residue_zeros(lam.real, r.real, T)
        assert np.allclose(zeros, ev, rtol=1e-6, atol=1e-6 * np.max(np.abs(ev)))


def test_residue_seed_is_stable_and_damps_each_vibration_mode():
    """The seed at T = 1 / sqrt(lambda_pendulum): 1 - K g0 near -(1 + margin), every internal
    eigenvalue stable, and the zero near each vibration frequency with a damping ratio within
    30 % of SEED_DAMPING (the seed's rule is first order in the residues)."""
    form, q0, lin = _flexcart(2)
    Wd, lam = modal_basis(lin)
    margin = 1.0
    T = 1.0 / np.sqrt(lam.max())
    K = residue_seed(lin, Wd, lam, T, margin) @ Wd
    assert 1.0 - float(K[0] @ lin.g0[:, 0]) == pytest.approx(-(1.0 + margin), rel=0.05)
    ev = np.linalg.eigvals(internal_dynamics(form, q0, K, T))
    assert np.max(ev.real) < 0.0
    for w in np.sqrt(-lam[lam < 0.0]):
        near = ev[np.argmin(np.abs(np.abs(ev) - w))]
        assert -near.real / abs(near) == pytest.approx(SEED_DAMPING, rel=0.3)


def test_no_modal_basis_without_coupling_or_with_one_shape_variable():
    """g0 = 0 (the SFLFJM in q_r coordinates) or one shape variable: the search over K's entries only."""
    from umsctl.paper import tip_coordinates

    plant = load_plant("sflfjm")
    sflfjm = UMSForm(tip_coordinates(plant))
    assert modal_basis(_InternalLinearisation(sflfjm, np.zeros(plant.n))) is None
    cart = UMSForm(load_plant("cartpole"))
    assert modal_basis(_InternalLinearisation(cart, np.zeros(2))) is None


def test_flexcart_design_gain_margin_one():
    """The search over K's entries finds no stabilising K at margin 1 on the flexcart (best
    abscissa +0.06 1/s before the modal search); with it: stable, the margin held, no internal
    eigenvalue faster than SPEED_LIMIT times the shape dynamics' fastest open-loop |lambda|
    (undamped: sqrt(max |eig F_qs|), 8256 1/s, the second mode with the cart held), checked on the
    internal dynamics recomputed from K and T."""
    form, q0, lin = _flexcart(2)
    gd = design_gain(form, q0, margin=1.0)
    ev = np.linalg.eigvals(internal_dynamics(form, q0, gd.K, gd.T))
    assert np.max(ev.real) == pytest.approx(gd.abscissa, rel=1e-9) and gd.abscissa < -2.0
    assert abs(1.0 - float(gd.K[0] @ lin.g0[:, 0])) >= 1.0 - 1e-12
    fastest_mode = np.sqrt(np.max(np.abs(np.linalg.eigvals(lin.Fqs))))
    assert np.max(np.abs(ev)) <= SPEED_LIMIT * lin.rho and lin.rho == pytest.approx(fastest_mode, rel=1e-12)
