"""The outcome of one controller's run: the raw simulation, its design-coordinate signals and metrics.

Produced by :func:`umsctl.simulation.runner.derive_outcome`; read by the result files
(:mod:`umsctl.simulation.results_io`), the figures and the viewer. Its own module so that those
readers do not depend on the runner.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from umsctl.simulation.metrics import Metrics
from umsctl.simulation.simulator import SimulationResult


@dataclass
class RunOutcome:
    """One controller's run with its derived signals (design coordinates) and metrics.

    Attributes
    ----------
    label, type : str
        The scenario's label and the controller type.
    result : SimulationResult
        Raw run in the plant's coordinates.
    names, units : tuple of str
        Design coordinate names and units (n).
    input_units : tuple of str
        Unit of each input (``N m`` or ``N``).
    output : int
        Index of the output coordinate (settling time, overshoot, IAE).
    q, v : numpy.ndarray, shape (T, n)
        Design coordinates and velocities.
    error : numpy.ndarray, shape (T, n)
        Tracking error e = q - q_d(t).
    error_rate : numpy.ndarray, shape (T, n)
        e_dot = v - v_d(t).
    momentum_error : numpy.ndarray, shape (T, n)
        p_e = Mbar(q) e_dot (the paper's Figs. 6-9); computed from ``mass_matrix`` on first
        access (one mass matrix per output sample: the result files and figures read it, the
        sweep and batch summaries do not).
    tip_deflection : numpy.ndarray, shape (T,) or None
        xi(L, t) = sum phi_i(L) delta_i in m.
    metrics : Metrics
    design : dict or None
        The controller's design (``controller.design()``, JSON-ready), read after the run.
    mass_matrix : callable
        ``mass_matrix(q) -> (n, n)`` of the design plant, for ``momentum_error``.
    """

    label: str
    type: str
    result: SimulationResult
    names: tuple[str, ...]
    units: tuple[str, ...]
    input_units: tuple[str, ...]
    output: int
    q: np.ndarray
    v: np.ndarray
    error: np.ndarray
    error_rate: np.ndarray
    tip_deflection: np.ndarray | None
    metrics: Metrics
    trim_correction: np.ndarray | None = None
    design: dict | None = None
    mass_matrix: Callable[[np.ndarray], np.ndarray] | None = field(default=None, repr=False)

    @cached_property
    def momentum_error(self) -> np.ndarray:
        """p_e = Mbar(q) e_dot, shape (T, n), in N m s (angles) or N s (lengths)."""
        if self.mass_matrix is None:
            raise ValueError("this outcome has no mass matrix to compute the momentum error from")
        return np.array([self.mass_matrix(q) @ ed for q, ed in zip(self.q, self.error_rate)]).reshape(self.error.shape)

    @property
    def momentum_units(self) -> tuple[str, ...]:
        """Unit of each row of p_e = Mbar e_dot: N m s for an angle's equation, N s for a length's."""
        return tuple("N m s" if u == "rad" else "N s" for u in self.units)

    @property
    def output_unit(self) -> str:
        """Unit of the output coordinate (rad or m)."""
        return self.units[self.output]

    def summary(self) -> dict:
        """The JSON record of ``umsctl simulate/compare``."""
        r = self.result
        final = np.concatenate([self.error[-1:], self.error_rate[-1:]]).T.ravel() if r.t.size else []
        return {"controller": self.label, "type": self.type, "diverged": r.diverged,
                "t_diverged": r.t_diverged, **self.metrics.as_dict(),
                "final_state_error": [float(x) for x in final], "wall_time": r.wall_time,
                "n_evaluations": r.n_evaluations, "reason": r.reason,
                **({} if self.trim_correction is None else {"trim_correction": self.trim_correction.tolist()}),
                "design": self.design}
