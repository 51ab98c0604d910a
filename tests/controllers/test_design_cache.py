"""The on-disk cache of the K design (umsctl.cache): a new process gets the same design without a search."""

from __future__ import annotations

import numpy as np
import pytest

from umsctl.controllers.backstepping import design as design_module
from umsctl.controllers.backstepping.design import design_gain
from umsctl.paper import tip_coordinates
from umsctl.plant import load_plant
from umsctl.ums import UMSForm

Q_D = np.array([np.pi / 2, np.pi / 4, 0.0, 0.0])


def test_design_is_cached_on_disk_and_reused_without_a_search(tmp_path, monkeypatch):
    monkeypatch.setenv("UMSCTL_CACHE_DIR", str(tmp_path))
    form = UMSForm(tip_coordinates(load_plant("sflfjm")))
    monkeypatch.setattr(design_module, "_DESIGNS", {})
    first = design_gain(form, Q_D)
    files = list((tmp_path / "design_gain").glob("*.json"))
    assert len(files) == 1
    monkeypatch.setattr(design_module, "_DESIGNS", {})            # as in a new process
    monkeypatch.setattr(design_module, "minimize", lambda *a, **k: pytest.fail("searched again"))
    second = design_gain(form, Q_D)
    np.testing.assert_array_equal(second.K, first.K)
    np.testing.assert_array_equal(second.eigenvalues, first.eigenvalues)
    assert second.margin == first.margin and second.abscissa == first.abscissa and second.T == first.T
    # the cached (K, T) really is the design: its internal dynamics have the cached eigenvalues
    ev = np.linalg.eigvals(design_module.internal_dynamics(form, Q_D, second.K, second.T))
    np.testing.assert_allclose(np.sort_complex(ev), np.sort_complex(second.eigenvalues), rtol=1e-12)


def test_other_options_and_a_corrupt_entry_are_not_taken_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("UMSCTL_CACHE_DIR", str(tmp_path))
    form = UMSForm(tip_coordinates(load_plant("sflfjm")))
    monkeypatch.setattr(design_module, "_DESIGNS", {})
    design_gain(form, Q_D)
    for path in (tmp_path / "design_gain").glob("*.json"):
        path.write_text("{not json")
    monkeypatch.setattr(design_module, "_DESIGNS", {})
    again = design_gain(form, Q_D)                                    # recomputed, not a crash
    assert again.abscissa < 0
    monkeypatch.setattr(design_module, "_DESIGNS", {})
    other = design_gain(form, Q_D, max_gain=5.0)
    assert np.max(np.abs(other.K)) <= 5.0 + 1e-9
    assert len(list((tmp_path / "design_gain").glob("*.json"))) == 2


def test_cache_off_and_unwritable_folder_are_harmless(tmp_path, monkeypatch):
    form = UMSForm(tip_coordinates(load_plant("sflfjm")))
    monkeypatch.setenv("UMSCTL_CACHE_DIR", "")
    monkeypatch.setattr(design_module, "_DESIGNS", {})
    assert design_gain(form, Q_D).abscissa < 0
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("UMSCTL_CACHE_DIR", str(blocker / "below-a-file"))
    monkeypatch.setattr(design_module, "_DESIGNS", {})
    assert design_gain(form, Q_D).abscissa < 0
