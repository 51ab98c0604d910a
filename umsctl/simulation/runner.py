"""Run the controllers of a scenario: plant -> controller -> simulator -> outcomes with metrics.

This is the one place where a :class:`~umsctl.simulation.scenario.Scenario` becomes objects:
the plant (theta coordinates, integrated), its design coordinates (the paper's tip
coordinates, in which states, references and metrics are expressed), the reference and the
controllers from the registry.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from umsctl.controllers.base import Controller
from umsctl.controllers.registry import DesignContext, make_controller
from umsctl.controllers.report import continuous_eigenvalues, sample_rate_warning
from umsctl.exceptions import DesignWarning, ScenarioError, UmsctlError
from umsctl.plant import PinocchioPlant, Plant, load_plant
from umsctl.plant.coordinates import TransformedPlant, coordinate_system
from umsctl.simulation.metrics import compute_metrics
from umsctl.simulation.outcome import RunOutcome
from umsctl.simulation.scenario import ControllerSpec, PlantSpec, ReferenceSpec, Scenario, check_state_lengths
from umsctl.simulation.simulator import SimulationResult, simulate
from umsctl.simulation.truth import MeasuredController, embed_state, measurement_index
from umsctl.trajectories import Reference, Regulation
from umsctl.trajectories.quintic import QuinticWithShapeDynamics
from umsctl.ums.equilibrium import trim
from umsctl.ums.form import UMSForm


def build_plant(spec: PlantSpec, path: Path | None = None, table: str = "plant") -> PinocchioPlant:
    """The plant of a ``[plant]`` (or ``[truth]``) table; errors name the scenario file."""
    try:
        return load_plant(spec.model, variant=spec.variant, n_modes=spec.n_modes, plane=spec.plane,
                          actuated=None if spec.actuated is None else list(spec.actuated),
                          mode_family=spec.mode_family, damping_ratio=spec.damping_ratio,
                          parameters=spec.parameters)
    except UmsctlError as exc:
        raise ScenarioError(f"{path}: [{table}] {exc}") from None


def simulated_plant(scenario: Scenario, plant: PinocchioPlant) -> PinocchioPlant:
    """The plant that is integrated: the ``[truth]`` table's, or ``plant`` (the design plant)."""
    return plant if scenario.truth is None else build_plant(scenario.truth, scenario.path, "truth")


def reference_from_spec(spec: ReferenceSpec, design: Plant, t_final: float, path: Path | None = None) -> Reference:
    """The reference object of a ``[reference]`` table, in the design coordinates.

    ``regulation``: the constant ``state`` (its velocities must be zero); with ``trim = true``
    the nearest equilibrium the input can hold (:func:`umsctl.ums.equilibrium.trim`; the
    correction is on ``reference.trim_correction``). ``quintic``: the
    external (actuated) coordinates move from ``start`` to ``goal`` and the shape coordinates
    follow Eq. 6 (:class:`~umsctl.trajectories.quintic.QuinticWithShapeDynamics`); the shape
    entries of ``goal`` are not used.
    """
    if spec.kind == "regulation":
        x = spec.state.reshape(-1, 2)
        if np.any(x[:, 1]):
            raise ScenarioError(f"{path}: reference.state: a regulation set point must have zero velocities")
        if not spec.trim:
            return Regulation(x[:, 0], design.names)
        try:
            point = trim(design, x[:, 0])
        except UmsctlError as exc:
            raise ScenarioError(f"{path}: reference.trim: {exc}") from None
        reference = Regulation(point.q, design.names)
        reference.trim_correction = point.q - x[:, 0]
        return reference
    form = UMSForm(design)
    start, goal = spec.start.reshape(-1, 2), spec.goal.reshape(-1, 2)
    if np.any(start[:, 1]) or np.any(goal[:, 1]):
        raise ScenarioError(f"{path}: reference: a quintic moves rest to rest; start and goal velocities must be zero")
    return QuinticWithShapeDynamics(form, start[:, 0], goal[form.ix, 0], spec.duration, t_final, spec.t_start)


def design_plant(plant: PinocchioPlant, coordinates: str | None, path: Path | None = None) -> Plant:
    """The plant in the scenario's coordinates (:func:`~umsctl.plant.coordinates.coordinate_system`:
    ``plant.coordinates``, else the model's default); errors name the scenario file."""
    try:
        return coordinate_system(plant, coordinates)
    except UmsctlError as exc:
        which = "the model's default coordinates" if coordinates is None else f"plant.coordinates = {coordinates!r}"
        raise ScenarioError(f"{path}: {which}: {exc} (use coordinates = 'joint')") from None


def output_index(scenario: Scenario, design: Plant) -> int:
    """Index of the output coordinate (``plant.output``, default the first coordinate)."""
    name = scenario.plant.output or design.names[0]
    if name not in design.names:
        raise ScenarioError(f"{scenario.path}: plant.output {name!r} is not a coordinate "
                            f"({', '.join(design.names)})")
    return design.names.index(name)


def run_controller(scenario: Scenario, spec: ControllerSpec, plant: PinocchioPlant | None = None,
                   t_final: float | None = None, progress=None, *, truth: PinocchioPlant | None = None,
                   controller: Controller | None = None) -> RunOutcome:
    """Build and simulate one controller of the scenario.

    The controller is designed on ``[plant]`` and simulated on ``[truth]`` when the scenario
    has one (:mod:`umsctl.simulation.truth`: it measures the truth's coordinates that the
    design plant has; the truth's extra modes start at rest).

    Parameters
    ----------
    scenario : Scenario
    spec : ControllerSpec
    plant : PinocchioPlant, optional
        Reuse an already built design plant.
    t_final : float, optional
        Override the scenario's duration (s).
    progress : callable, optional
        ``progress(t)`` during the run.
    truth : PinocchioPlant, optional
        Reuse an already built simulated plant (default: :func:`simulated_plant`).
    controller : Controller, optional
        Reuse a controller already designed for this plant, reference and duration.
    """
    plant = plant or build_plant(scenario.plant, scenario.path)
    check_state_lengths(scenario, plant.n)
    truth = truth or simulated_plant(scenario, plant)
    design = design_plant(plant, scenario.plant.coordinates, scenario.path)
    t_end = scenario.settings.t_final if t_final is None else t_final
    reference = reference_from_spec(scenario.reference, design, t_end, scenario.path)
    if controller is None:
        controller = build_controller(scenario, spec, design, reference)
    x0 = initial_state(scenario, design).reshape(-1, 2)
    q0, v0 = _to_plant(design, x0[:, 0]), _to_plant(design, x0[:, 1])
    settings = scenario.settings if t_final is None else replace(scenario.settings, t_final=t_final)
    measured, law = None, controller
    if truth is not plant:
        measured = measurement_index(plant, truth, scenario.path)
        law = MeasuredController(controller, measured)
        q0, v0 = embed_state(truth, measured, q0), embed_state(truth, measured, v0)
    result = simulate(truth, law, q0, v0, settings, progress=progress)
    outcome = derive_outcome(spec, result, truth, design, reference, output_index(scenario, design), measured)
    outcome.design = controller_design(controller)   # after the run: it reports what the run saw
    return outcome


def build_controller(scenario: Scenario, spec: ControllerSpec, design: Plant, reference: Reference) -> Controller:
    """The controller of ``spec`` (named by its label) on the design plant, built with the run's
    :class:`~umsctl.controllers.registry.DesignContext` (sample time from ``control_rate``, the
    scenario's start state); errors name the file and the controller. Warns
    (:class:`~umsctl.exceptions.DesignWarning`, one line) when the sample rate cannot represent
    the design (:func:`~umsctl.controllers.report.sample_rate_warning`)."""
    rate = scenario.settings.control_rate
    context = DesignContext(None if rate is None else 1.0 / rate, initial_state(scenario, design))
    try:
        controller = make_controller(spec.type, design, reference, spec.preset, context, **spec.gains)
    except UmsctlError as exc:   # same class, with the file and the controller named
        raise type(exc)(f"{scenario.path}: controller {spec.label!r}: {exc}") from None
    controller.name = spec.label
    record = controller_design(controller)
    message = None if record is None else sample_rate_warning(spec.label, continuous_eigenvalues(record),
                                                              context.sample_time)
    if message:
        warnings.warn(f"{scenario.path}: {message}", DesignWarning, stacklevel=2)
    return controller


def controller_design(controller: Controller) -> dict | None:
    """``controller.design()`` (a JSON-ready dict) if the controller reports one, else None."""
    report = getattr(controller, "design", None)
    return report() if callable(report) else None


def initial_state(scenario: Scenario, design: Plant) -> np.ndarray:
    """The scenario's initial state (2n,) in interleaved order, design coordinates; rest at zero if none."""
    return np.zeros(2 * design.n) if scenario.initial_state is None else scenario.initial_state


def _to_plant(design: Plant, x: np.ndarray) -> np.ndarray:
    return design.to_base(x) if isinstance(design, TransformedPlant) else np.asarray(x, dtype=float)


def derive_outcome(spec: ControllerSpec, result: SimulationResult, plant: PinocchioPlant,
                   design: Plant, reference: Reference, output: int,
                   measured: np.ndarray | None = None) -> RunOutcome:
    """Design-coordinate signals, errors, momenta and metrics of a raw run.

    ``plant`` is the simulated plant; ``measured`` (n_design,) the indices of the design
    plant's coordinates among its coordinates (None: the same plant). The tip deflection is
    the simulated plant's, with all its modes.
    """
    transformed = isinstance(design, TransformedPlant)
    rq, rv = (result.q, result.v) if measured is None else (result.q[:, measured], result.v[:, measured])
    q = rq @ design.T_inv.T if transformed else rq
    v = rv @ design.T_inv.T if transformed else rv
    qd = np.empty_like(q)
    vd = np.empty_like(v)
    for i, t in enumerate(result.t):
        qd[i], vd[i], _ = reference(t)
    e, ed = q - qd, v - vd
    tip = None
    if plant.flexible_layers:
        layer = plant.flexible_layers[0]
        tip = result.q[:, layer.sd] @ layer.integrals.tip
    metrics = compute_metrics(result.t, q[:, output], qd[:, output], result.tau, tip, result.diverged)
    return RunOutcome(spec.label, spec.type, result, tuple(design.names), tuple(design.units),
                      design.input_units, output, q, v, e, ed, tip, metrics,
                      getattr(reference, "trim_correction", None), mass_matrix=design.mass_matrix)
