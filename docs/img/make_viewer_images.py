"""Regenerate the viewer screenshots of the README and docs/viewer.md.

    python docs/img/make_viewer_images.py        # needs /usr/bin/chromium

* ``viewer.png``: ``umsctl view sflfjm`` at a bent configuration (default deflection scale);
* ``viewer-animation.png``: the paper's regulation (Section 5, paper variant, 5 s) with the PD,
  SMC and LQR controllers side by side, mid-swing, from the static HTML export.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

import numpy as np

from umsctl.controllers.lqr import LQRController
from umsctl.controllers.pd import PDController
from umsctl.controllers.sliding_mode import SlidingModeController
from umsctl.plant import load_plant
from umsctl.simulation.simulator import SimulationSettings, simulate
from umsctl.viz import write_html

HERE = Path(__file__).resolve().parent


def screenshot(url: str, budget_ms: int, out: Path) -> None:
    """Headless Chromium screenshot (1024 x 768) after ``budget_ms`` of virtual time."""
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(["/usr/bin/chromium", "--headless", "--no-sandbox", "--disable-gpu",
                        "--disable-background-networking", "--disable-component-update",
                        "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
                        f"--user-data-dir={profile}", "--window-size=1024,768",
                        f"--virtual-time-budget={budget_ms}", f"--screenshot={out}", url],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120, check=True)


def main() -> None:
    plant = load_plant("sflfjm", variant="paper")
    settings = SimulationSettings(t_final=5.0, output_rate=200, rtol=1e-8, atol=1e-10)
    runs = []
    for label, make in (("PD", PDController), ("SMC", SlidingModeController), ("LQR", LQRController)):
        result = simulate(plant, make(plant), np.zeros(4), np.zeros(4), settings)
        runs.append((label, result.t, result.q))
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "runs.html"
        info = write_html(page, plant, runs)
        print(info.describe())
        screenshot(page.as_uri(), 900, HERE / "viewer-animation.png")
        still = Path(tmp) / "still.html"
        q = np.array([0.6, 0.5, 2.0e-3, -3.0e-4])    # theta_J, theta_L (rad), delta1, delta2 (m)
        info = write_html(still, plant, [("sflfjm (paper)", np.zeros(1), q[None, :])])
        print(info.describe())
        screenshot(still.as_uri(), 1000, HERE / "viewer.png")


if __name__ == "__main__":
    main()
