"""Run the controllers of a scenario: plant -> controller -> simulator -> outcomes with metrics.

This is the one place where a :class:`~umsctl.simulation.scenario.Scenario` becomes objects:
the plant (theta coordinates, integrated), its design coordinates (the paper's tip
coordinates, in which states, references and metrics are expressed), the reference and the
controllers from the registry.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from umsctl.controllers.registry import make_controller
from umsctl.exceptions import ScenarioError, UmsctlError
from umsctl.plant import PinocchioPlant, Plant, load_plant, tip_coordinates
from umsctl.plant.coordinates import TransformedPlant
from umsctl.simulation.metrics import Metrics, compute_metrics
from umsctl.simulation.scenario import ControllerSpec, PlantSpec, ReferenceSpec, Scenario
from umsctl.simulation.simulator import SimulationResult, simulate
from umsctl.trajectories import Reference, Regulation
from umsctl.trajectories.quintic import QuinticWithShapeDynamics
from umsctl.ums.form import UMSForm


def build_plant(spec: PlantSpec, path: Path | None = None) -> PinocchioPlant:
    """The integrated plant of a ``[plant]`` table; errors name the scenario file."""
    try:
        return load_plant(spec.model, variant=spec.variant, n_modes=spec.n_modes, plane=spec.plane,
                          actuated=None if spec.actuated is None else list(spec.actuated))
    except UmsctlError as exc:
        raise ScenarioError(f"{path}: [plant] {exc}") from None


def reference_from_spec(spec: ReferenceSpec, design: Plant, t_final: float, path: Path | None = None) -> Reference:
    """The reference object of a ``[reference]`` table, in the design coordinates.

    ``regulation``: the constant ``state`` (its velocities must be zero). ``quintic``: the
    external (actuated) coordinates move from ``start`` to ``goal`` and the shape coordinates
    follow Eq. 6 (:class:`~umsctl.trajectories.quintic.QuinticWithShapeDynamics`); the shape
    entries of ``goal`` are not used.
    """
    if spec.kind == "regulation":
        x = spec.state.reshape(-1, 2)
        if np.any(x[:, 1]):
            raise ScenarioError(f"{path}: reference.state: a regulation set point must have zero velocities")
        return Regulation(x[:, 0], design.names)
    form = UMSForm(design)
    start, goal = spec.start.reshape(-1, 2), spec.goal.reshape(-1, 2)
    if np.any(start[:, 1]) or np.any(goal[:, 1]):
        raise ScenarioError(f"{path}: reference: a quintic moves rest to rest; start and goal velocities must be zero")
    return QuinticWithShapeDynamics(form, start[:, 0], goal[form.ix, 0], spec.duration, t_final, spec.t_start)


def design_plant(plant: PinocchioPlant, coordinates: str, path: Path | None = None) -> Plant:
    """The plant in the scenario's coordinates: ``"tip"`` (Eq. 31) or ``"joint"``."""
    if coordinates == "joint":
        return plant
    try:
        return tip_coordinates(plant)
    except UmsctlError as exc:
        raise ScenarioError(f"{path}: plant.coordinates = 'tip': {exc} (use coordinates = 'joint')") from None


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
        p_e = Mbar(q) e_dot (the paper's Figs. 6-9).
    tip_deflection : numpy.ndarray, shape (T,) or None
        xi(L, t) = sum phi_i(L) delta_i in m.
    metrics : Metrics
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
    momentum_error: np.ndarray
    tip_deflection: np.ndarray | None
    metrics: Metrics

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
                "n_evaluations": r.n_evaluations, "reason": r.reason}


def output_index(scenario: Scenario, design: Plant) -> int:
    """Index of the output coordinate (``plant.output``, default the first coordinate)."""
    name = scenario.plant.output or design.names[0]
    if name not in design.names:
        raise ScenarioError(f"{scenario.path}: plant.output {name!r} is not a coordinate "
                            f"({', '.join(design.names)})")
    return design.names.index(name)


def run_controller(scenario: Scenario, spec: ControllerSpec, plant: PinocchioPlant | None = None,
                   t_final: float | None = None, progress=None) -> RunOutcome:
    """Build and simulate one controller of the scenario.

    Parameters
    ----------
    scenario : Scenario
    spec : ControllerSpec
    plant : PinocchioPlant, optional
        Reuse an already built plant.
    t_final : float, optional
        Override the scenario's duration (s).
    progress : callable, optional
        ``progress(t)`` during the run.
    """
    plant = plant or build_plant(scenario.plant, scenario.path)
    design = design_plant(plant, scenario.plant.coordinates, scenario.path)
    t_end = scenario.settings.t_final if t_final is None else t_final
    reference = reference_from_spec(scenario.reference, design, t_end, scenario.path)
    try:
        controller = make_controller(spec.type, plant, reference, **spec.gains)
    except TypeError as exc:
        raise ScenarioError(f"{scenario.path}: controller {spec.label!r}: {exc}") from None
    controller.name = spec.label
    x0 = scenario.initial_state.reshape(-1, 2)
    q0, v0 = _to_plant(design, x0[:, 0]), _to_plant(design, x0[:, 1])
    settings = scenario.settings if t_final is None else replace(scenario.settings, t_final=t_final)
    result = simulate(plant, controller, q0, v0, settings, progress=progress)
    return derive_outcome(spec, result, plant, design, reference, output_index(scenario, design))


def _to_plant(design: Plant, x: np.ndarray) -> np.ndarray:
    return design.to_base(x) if isinstance(design, TransformedPlant) else np.asarray(x, dtype=float)


def derive_outcome(spec: ControllerSpec, result: SimulationResult, plant: PinocchioPlant,
                   design: Plant, reference: Reference, output: int) -> RunOutcome:
    """Design-coordinate signals, errors, momenta and metrics of a raw run."""
    transformed = isinstance(design, TransformedPlant)
    q = result.q @ design.T_inv.T if transformed else result.q
    v = result.v @ design.T_inv.T if transformed else result.v
    qd = np.empty_like(q)
    vd = np.empty_like(v)
    for i, t in enumerate(result.t):
        qd[i], vd[i], _ = reference(t)
    e, ed = q - qd, v - vd
    pe = np.array([design.mass_matrix(q[i]) @ ed[i] for i in range(len(result.t))]).reshape(e.shape)
    tip = None
    if plant.layers:
        layer = plant.layers[0]
        tip = result.q[:, layer.sd] @ layer.integrals.tip
    metrics = compute_metrics(result.t, q[:, output], qd[:, output], result.tau, tip, result.diverged)
    return RunOutcome(spec.label, spec.type, result, tuple(design.names), tuple(design.units),
                      design.input_units, output, q, v, e, ed, pe, tip, metrics)
