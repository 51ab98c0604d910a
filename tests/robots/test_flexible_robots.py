"""The bundled robots with a flexible link on a moving body: flexarm (De Luca-Siciliano arm with
a flexible forearm) and flexcart (IP02 cart carrying the SFLFJM's Table 1 link).

Their dynamics are checked against an independent Lagrangian in tests/plant/test_floating_link.py;
here: the published numbers reach the plant, the classification, and the commands end to end.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from umsctl.plant import load_plant, resolve_model
from umsctl.ums import classify

SIMS = resolve_model("flexcart").parents[2] / "sims"


def _cli(capsys, *argv) -> tuple[int, str, str]:
    from umsctl.__main__ import main

    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_published_numbers_reach_the_plants():
    """Total masses and the static moments at rest, from the cited parameters (SI)."""
    arm = load_plant("flexarm")
    spec = arm.flexible_layers[0].spec
    assert (spec.length, spec.mass_per_length, spec.bending_stiffness) == (0.5, 0.2, 1.0)
    assert (spec.tip_mass, spec.tip_inertia) == (0.1, 0.5e-3)
    # Rigid inertia about the shoulder at q = 0 (straight arm): upper rod, hubs, elbow mass,
    # forearm rod and payload; the modal block adds nothing at delta = 0.
    L1 = L2 = 0.5
    I0 = (0.2 * L1 ** 3 / 3 + 0.1 + 1.0 * L1 ** 2 + 0.1
          + 0.2 * ((L1 + L2) ** 3 - L1 ** 3) / 3 + 0.1 * (L1 + L2) ** 2 + 0.5e-3)
    assert arm.mass_matrix(np.zeros(4))[0, 0] == pytest.approx(I0, rel=1e-12)
    cart = load_plant("flexcart")
    assert cart.mass_matrix(np.zeros(4))[0, 0] == pytest.approx(1.0731266414532829 + 0.0549 * 0.3 + 0.19, rel=1e-12)
    assert cart.flexible_layers[0].spec.bending_stiffness == pytest.approx(20e9 * 833.3e-12)


def test_classification():
    c = classify(load_plant("flexcart"))
    assert (c.class_name, c.external, c.shape) == ("IIb", ("cart",), ("pendulum", "delta1", "delta2"))
    c = classify(load_plant("flexarm", plane="vertical", actuated=["shoulder"]))
    assert c.class_name.startswith("II") and c.shape == ("elbow", "delta1", "delta2")
    assert not classify(load_plant("flexarm")).class_name.startswith("II")   # both joints driven


@pytest.mark.parametrize("name", ["flexarm", "flexcart"])
def test_linearize_json(name, capsys):
    status, out, _ = _cli(capsys, "linearize", name, "--json")
    assert status == 0
    data = json.loads(out)
    A = np.array(data["A"])
    assert A.shape == (8, 8) and np.all(np.isfinite(A))


@pytest.mark.parametrize("name", ["flexarm", pytest.param("flexcart", marks=pytest.mark.slow)])   # flexcart: 10 s
def test_scenarios_run(name, capsys):
    """A 0.02 s compare of each scenario runs all four controllers without diverging, the two
    default designs among them (before the K search in modal residues no default backstepping
    design passed its check run on the flexcart: docs/robots.md)."""
    status, out, _ = _cli(capsys, "compare", SIMS / f"{name}.toml", "--t-final", "0.02", "--json")
    results = {r["controller"]: r for r in json.loads(out)["results"]}
    assert set(results) == {"backstepping", "backstepping-default", "LQR", "LQR-default"}
    assert status == 0
    assert not any(r["diverged"] for r in results.values())


@pytest.mark.slow
def test_flexcart_default_backstepping_regulates(capsys):
    """No gains, the scenario's 0.05 rad tilt, 10 s: the state error ends below 1e-6 of its start,
    the tip deflection below 1e-9 m, and Eq. 20 far from singular along the run (|1 - K b| >= 0.5)."""
    status, out, _ = _cli(capsys, "simulate", SIMS / "flexcart.toml", "--controller", "backstepping-default", "--json")
    assert status == 0
    (record,) = json.loads(out)["results"]
    assert not record["diverged"]
    assert np.linalg.norm(record["final_state_error"]) <= 1e-6 * 0.05
    assert abs(record["residual_tip_deflection"]) <= 1e-9
    design = record["design"]
    assert design["min_abs_det_I_minus_K_b_seen"] >= 0.5 and design["margin"] >= 0.5
