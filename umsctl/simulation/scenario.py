"""Scenario files: TOML (read with :mod:`tomllib`), validated strictly.

A scenario names the plant, the initial state, the reference, the simulation settings and the
controllers to run. Unknown keys, wrong types, non-positive durations, tolerances or rates,
states of the wrong length, labels that are not safe file names, gains that are not numbers and
work beyond the limits (:func:`check_work`: samples, control samples, steps, controllers)
are errors naming the key and the file, raised before anything is built or allocated. The
format is documented in ``docs/scenarios.md``; ``sims/paper_regulation.toml`` is the paper's Section 5 experiment.

States are written in interleaved order ``(q1, q1_dot, q2, q2_dot, ...)`` in the scenario's
coordinates (``coordinates = "tip"``: the paper's ``(q_r, theta_L, delta1, ...)``, Eq. 44;
``"joint"``: the plant's own). Numbers may be written as strings with ``pi`` (``"pi/2"``).
"""

from __future__ import annotations

import ast
import math
import operator
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from umsctl.exceptions import ScenarioError
from umsctl.plant.coordinates import COORDINATE_SYSTEMS
from umsctl.plant.modes import MODE_FAMILIES
from umsctl.simulation.simulator import FIXED_STEP, INTEGRATORS, SimulationSettings


@dataclass(frozen=True)
class PlantSpec:
    """The ``[plant]`` table (or ``[truth]``); ``parameters`` by name (:mod:`umsctl.plant.overrides`)."""

    model: str
    variant: str | None = None
    n_modes: int | None = None
    plane: str | None = None
    actuated: tuple[str, ...] | None = None
    coordinates: str | None = None
    output: str | None = None
    mode_family: str | None = None
    #: Modal damping ratio(s) of every flexible link (one value or one per mode), overriding the URDF's.
    damping_ratio: float | tuple[float, ...] | None = None
    parameters: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ReferenceSpec:
    """The ``[reference]`` table: ``kind`` and its parameters (states as (2n,) arrays)."""

    kind: str
    state: np.ndarray | None = None
    start: np.ndarray | None = None
    goal: np.ndarray | None = None
    t_start: float = 0.0
    duration: float | None = None
    trim: bool = False


@dataclass(frozen=True)
class ControllerSpec:
    """One ``[[controller]]`` entry: the registry ``type``, a ``label``, its ``gains`` and an
    optional gain ``preset`` (:data:`umsctl.controllers.registry.GAIN_PRESETS`)."""

    type: str
    label: str
    gains: dict[str, Any] = field(default_factory=dict)
    preset: str | None = None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file."""

    path: Path
    title: str
    plant: PlantSpec
    initial_state: np.ndarray | None
    reference: ReferenceSpec
    settings: SimulationSettings
    controllers: tuple[ControllerSpec, ...]
    truth: PlantSpec | None = None

    def controller(self, label: str) -> ControllerSpec:
        """The controller entry with this label (or type); ScenarioError if there is none."""
        for c in self.controllers:
            if label in (c.label, c.type):
                return c
        known = ", ".join(c.label for c in self.controllers)
        raise ScenarioError(f"{self.path}: no controller {label!r} (controllers: {known})")


#: Largest number of stored samples, t_final * output_rate + 1 (each is a row of the CSV).
MAX_OUTPUT_SAMPLES = 1_000_000
#: Largest number of control samples t_final * control_rate (each a separate integration).
MAX_CONTROL_SAMPLES = 1_000_000
#: Largest number of integrator steps asked for: t_final / dt for ``rk4`` and ``etd2``, and the least number
#: of steps an adaptive integrator takes, t_final / max_step.
MAX_STEPS = 100_000_000
#: Largest number of ``[[controller]]`` entries in one scenario.
MAX_CONTROLLERS = 64
#: A controller label names its CSV file: a letter or digit, then letters, digits, ``_ . + -``,
#: at most 64 characters (no path separators, no leading dot, no spaces).
LABEL_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")


def check_label(label: str) -> str:
    """``label`` if it is a safe file name (:data:`LABEL_PATTERN`), else the reason it is not."""
    if LABEL_PATTERN.fullmatch(label):
        return ""
    return ("must be a file name of letters, digits and _ . + - (starting with a letter or digit, "
            f"at most 64 characters), got {label!r}")


def check_work(settings: SimulationSettings, where: str) -> None:
    """Refuse settings whose work or memory is beyond the limits, before anything is allocated.

    Also refuses an ``output_rate`` below 1/t_final, which would store a single sample (and
    metrics of one point).

    Parameters
    ----------
    settings : SimulationSettings
    where : str
        Prefix of the message (the scenario file, or the command-line option).

    Raises
    ------
    ScenarioError
        Naming the settings and the limit.
    """
    s = settings
    samples = s.t_final * s.output_rate
    if samples < 1.0:
        raise ScenarioError(f"{where}: output_rate = {s.output_rate:g} Hz over t_final = {s.t_final:g} s "
                            f"stores fewer than 2 samples; output_rate must be >= 1/t_final = "
                            f"{1.0 / s.t_final:.6g} Hz")
    if samples + 1 > MAX_OUTPUT_SAMPLES:
        raise ScenarioError(f"{where}: t_final * output_rate = {s.t_final:g} s * {s.output_rate:g} Hz asks for "
                            f"{samples:.3g} samples, more than the limit of {MAX_OUTPUT_SAMPLES:,} "
                            "(lower output_rate or t_final)")
    if s.control_rate is not None and s.t_final * s.control_rate > MAX_CONTROL_SAMPLES:
        raise ScenarioError(f"{where}: t_final * control_rate = {s.t_final:g} s * {s.control_rate:g} Hz asks "
                            f"for {s.t_final * s.control_rate:.3g} control samples, more than the limit of "
                            f"{MAX_CONTROL_SAMPLES:,}")
    key, step = ("dt", s.dt) if s.integrator in FIXED_STEP else ("max_step", s.max_step)
    if s.t_final / step > MAX_STEPS:
        raise ScenarioError(f"{where}: t_final / {key} = {s.t_final:g} s / {step:g} s asks for "
                            f"{s.t_final / step:.3g} integrator steps ({s.integrator}), more than the limit of {MAX_STEPS:,}")


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def parse_number(text: str) -> float:
    """A number or arithmetic on numbers and ``pi`` (``"pi/2"``, ``"-3*pi/4"``); ValueError else."""
    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            return -ev(node.operand) if isinstance(node.op, ast.USub) else ev(node.operand)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)
    try:
        value = ev(ast.parse(str(text).strip(), mode="eval").body)
    except (SyntaxError, ZeroDivisionError, RecursionError, OverflowError, MemoryError):
        raise ValueError(text) from None
    return value


def _to_float(value: int | float) -> float:
    """A TOML number as a float; an integer beyond the float range is a ValueError."""
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{value} is beyond the floating-point range (about 1.8e308)") from None


def _finite(value: int | float) -> bool:
    """True for a finite number within the float range (a huge TOML integer is not)."""
    try:
        return math.isfinite(_to_float(value))
    except ValueError:
        return False


def _damping_ratio(pt: _Table) -> float | tuple[float, ...] | None:
    """``[plant] damping_ratio``: a number or a list of numbers, each finite and >= 0."""
    value = pt.get("damping_ratio", (float, list), None)
    values = value if isinstance(value, list) else [value]
    if value is not None and not (values and all(type(v) in (int, float) and _finite(v) and v >= 0
                                                 for v in values)):
        raise pt.err("damping_ratio", f"must be a number >= 0 or a list of them (one per mode), got {value!r}")
    return tuple(float(v) for v in value) if isinstance(value, list) else value


class _Table:
    """Typed, strict access to one TOML table; every error names the file and the key."""

    def __init__(self, path: Path, name: str, data: Any):
        if not isinstance(data, dict):
            raise ScenarioError(f"{path}: [{name}] must be a table, got {type(data).__name__}")
        self.path, self.name, self.data, self.used = path, name, data, set()

    def _key(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def err(self, key: str, msg: str) -> ScenarioError:
        return ScenarioError(f"{self.path}: {self._key(key)} {msg}")

    def get(self, key: str, kind: type | tuple, default: Any = ..., required: bool = False) -> Any:
        self.used.add(key)
        if key not in self.data:
            if required or default is ...:
                raise self.err(key, "is required")
            return default
        value = self.data[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if float in kinds and type(value) is int:
            try:
                value = _to_float(value)
            except ValueError as exc:
                raise self.err(key, f"must be a number within range: {exc}") from None
        if type(value) not in kinds:
            names = " or ".join(k.__name__ for k in kinds)
            raise self.err(key, f"must be {names}, got {value!r}")
        return value

    def positive(self, key: str, default: Any = ..., integer: bool = False) -> Any:
        value = self.get(key, int if integer else float, default)
        if key in self.data and not (math.isfinite(value) and value > 0):
            raise self.err(key, f"must be > 0, got {value!r}")
        return value

    def vector(self, key: str, length: int | None, required: bool = True) -> np.ndarray | None:
        if key not in self.data and not required:
            self.used.add(key)
            return None
        raw = self.get(key, list, required=True)
        try:
            vec = np.array([_to_float(v) if type(v) in (int, float) else parse_number(v)
                            if isinstance(v, str) else _bad() for v in raw])
        except (ValueError, TypeError):
            raise self.err(key, f"must be a list of numbers (strings with pi allowed), got {raw!r}") from None
        if length is not None and vec.size != length:
            raise self.err(key, f"must have {length} entries, got {vec.size}")
        if not np.all(np.isfinite(vec)):
            raise self.err(key, f"must be finite, got {raw!r}")
        return vec

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise self.err(unknown[0], f"is not a known key (known: {', '.join(sorted(self.used))})")


def _bad() -> float:
    raise TypeError


def _non_negative(table: _Table, key: str) -> float:
    value = table.get(key, float, 0.0)
    if not (math.isfinite(value) and value >= 0):
        raise table.err(key, f"must be >= 0, got {value!r}")
    return value


def _gain(table: _Table, key: str) -> float | list:
    """A gain: a number, a number string with pi, or a (nested) list of them; a list of names
    (``external``) is a gain made of strings, and so are the word options of
    :data:`~umsctl.controllers.report.WORD_GAINS` (``method = "auto"``); the options of
    :data:`~umsctl.controllers.report.SWITCH_GAINS` are true or false (``discrete = false``)."""
    from umsctl.controllers.report import SWITCH_GAINS, WORD_GAINS

    if key in SWITCH_GAINS:
        return table.get(key, bool)
    if key in WORD_GAINS:
        return table.get(key, str)
    raw = table.get(key, (int, float, str, list))

    def number(v):
        if type(v) in (int, float):
            return _to_float(v)
        if isinstance(v, str):
            return parse_number(v)
        if isinstance(v, list):
            return [number(x) for x in v]
        raise TypeError
    if isinstance(raw, list) and raw and all(isinstance(v, str) for v in raw):
        try:
            return number(raw)
        except ValueError:
            if all(v.isidentifier() for v in raw):
                return list(raw)  # coordinate names
    try:
        return number(raw)
    except (ValueError, TypeError):
        raise table.err(key, f"must be a number or a list of numbers (strings with pi allowed), got {raw!r}") from None


def load_scenario(path: str | Path, n_coordinates: int | None = None, data: dict | None = None) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
    n_coordinates : int, optional
        Number of plant coordinates n, to check state lengths (2n) now; when None they are
        checked by :func:`check_state_lengths` when the run is built (parsing builds no plant).
    data : dict, optional
        The file's TOML content, already read (and edited, as a sweep does); the file is not read.

    Raises
    ------
    ScenarioError
        With one line naming the file and the key.
    """
    path = Path(path)
    data = read_toml(path) if data is None else data
    top = _Table(path, "", data)
    known = ("title", "description", "plant", "truth", "initial", "reference", "simulation", "controller")
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise top.err(unknown[0], f"is not a known key (known: {', '.join(known)})")
    title = top.get("title", str, path.stem)
    top.get("description", str, "")

    pt = _Table(path, "plant", top.get("plant", dict, required=True))
    actuated = pt.get("actuated", list, None)
    if actuated is not None and not all(isinstance(a, str) for a in actuated):
        raise pt.err("actuated", f"must be a list of joint names, got {actuated!r}")
    coordinates = pt.get("coordinates", str, None)
    if coordinates is not None and coordinates not in COORDINATE_SYSTEMS:
        raise pt.err("coordinates", f"must be one of {', '.join(COORDINATE_SYSTEMS)}, got {coordinates!r}")
    mode_family = pt.get("mode_family", str, None)
    if mode_family is not None and mode_family not in MODE_FAMILIES:
        raise pt.err("mode_family", f"must be one of {', '.join(MODE_FAMILIES)}, got {mode_family!r}")
    plant = PlantSpec(pt.get("model", str, required=True), pt.get("variant", str, None),
                      pt.positive("n_modes", None, integer=True), pt.get("plane", str, None),
                      None if actuated is None else tuple(actuated), coordinates,
                      pt.get("output", str, None), mode_family, _damping_ratio(pt), _parameters(pt))
    pt.finish()
    truth = _truth(path, top.get("truth", dict, None), plant)

    nx = None if n_coordinates is None else 2 * n_coordinates

    it = _Table(path, "initial", top.get("initial", dict, {}))
    x0 = it.vector("state", nx, required=False)
    it.finish()

    rt = _Table(path, "reference", top.get("reference", dict, required=True))
    kind = rt.get("kind", str, required=True)
    if kind == "regulation":
        reference = ReferenceSpec(kind, state=rt.vector("state", nx), trim=rt.get("trim", bool, False))
    elif kind == "quintic":
        reference = ReferenceSpec(kind, start=rt.vector("start", nx), goal=rt.vector("goal", nx),
                                  t_start=_non_negative(rt, "t_start"),
                                  duration=rt.positive("duration"))
        from umsctl.trajectories.quintic import MIN_DURATION  # here: scipy.integrate stays out of start-up

        if reference.duration < MIN_DURATION:
            raise rt.err("duration", f"must be >= {MIN_DURATION:g} s, got {reference.duration!r}")
    else:
        raise rt.err("kind", f"must be 'regulation' or 'quintic', got {kind!r}")
    rt.finish()

    st = _Table(path, "simulation", top.get("simulation", dict, required=True))
    integrator = st.get("integrator", str, "auto")
    if integrator not in INTEGRATORS:
        raise st.err("integrator", f"must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    defaults = SimulationSettings()
    settings = SimulationSettings(
        t_final=st.positive("t_final"),
        integrator=integrator, jacobian=st.get("jacobian", bool, defaults.jacobian),
        jacobian_every=st.positive("jacobian_every", defaults.jacobian_every, integer=True),
        compiled=st.get("compiled", bool, defaults.compiled),
        rtol=st.positive("rtol", defaults.rtol), atol=st.positive("atol", defaults.atol),
        dt=st.positive("dt", defaults.dt), max_step=st.positive("max_step", defaults.max_step),
        control_rate=st.positive("control_rate", None), output_rate=st.positive("output_rate", defaults.output_rate),
        torque_limit=st.positive("torque_limit", None),
        max_state_norm=st.positive("max_state_norm", defaults.max_state_norm),
        min_step=st.positive("min_step", defaults.min_step))
    st.finish()
    check_work(settings, f"{path}: [simulation]")

    raw = top.get("controller", list, required=True)
    if not raw:
        raise top.err("controller", "must list at least one [[controller]]")
    if len(raw) > MAX_CONTROLLERS:
        raise top.err("controller", f"lists {len(raw)} controllers, more than the limit of {MAX_CONTROLLERS}")
    controllers = []
    for i, entry in enumerate(raw):
        ct = _Table(path, f"controller[{i}]", entry)
        ctype = ct.get("type", str, required=True)
        label = ct.get("label", str, ctype)
        if reason := check_label(label):
            raise ct.err("label", reason + " (it names the CSV file)")
        gt = _Table(path, f"controller[{i}] ({label!r}).gains", ct.get("gains", dict, {}))
        controllers.append(ControllerSpec(ctype, label, {key: _gain(gt, key) for key in gt.data},
                                          ct.get("preset", str, None)))
        ct.finish()
    labels = [c.label for c in controllers]
    if len({x.lower() for x in labels}) != len(labels):
        raise top.err("controller", f"labels must be unique (ignoring case: they name files), got {labels}")
    top.finish()
    scenario = Scenario(path, title, plant, x0, reference, settings, tuple(controllers), truth)
    if n_coordinates is not None:
        check_state_lengths(scenario, n_coordinates)
    return scenario


def check_state_lengths(scenario: Scenario, n_coordinates: int) -> None:
    """ScenarioError naming the file and key unless every state of the scenario has 2n entries."""
    nx = 2 * n_coordinates
    states = [("initial.state", scenario.initial_state), ("reference.state", scenario.reference.state),
              ("reference.start", scenario.reference.start), ("reference.goal", scenario.reference.goal)]
    for key, vec in states:
        if vec is not None and vec.size != nx:
            raise ScenarioError(f"{scenario.path}: {key} must have {nx} entries, got {vec.size}")


def read_toml(path: Path, what: str = "scenario") -> dict:
    """The TOML content of a file; ScenarioError naming it if it is missing or not TOML."""
    if not path.is_file():
        raise ScenarioError(f"{path}: no such {what} file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None


def _parameters(table: _Table) -> dict[str, Any]:
    """``[<table>.parameters]`` flattened to dotted names: ``payload.mass = 0.2`` (a TOML dotted
    key, i.e. a nested table) and ``"payload.mass" = 0.2`` (a quoted key) are the same name."""
    flat: dict[str, Any] = {}
    for name, value in dotted_items(table.get("parameters", dict, {})):
        if name in flat:
            raise table.err("parameters", f"gives {name!r} twice")
        if type(value) not in (int, float, str):
            raise table.err(f"parameters.{name}", f"must be a number or a string, got {value!r}")
        flat[name] = parse_number(value) if isinstance(value, str) and is_number(value) else value
    return flat


def dotted_items(node: dict, prefix: str = "") -> list[tuple[str, Any]]:
    """The leaves of nested TOML tables as (dotted name, value): ``{"a": {"b": 1}}`` -> ``[("a.b", 1)]``."""
    items = []
    for key, value in node.items():
        if isinstance(value, dict):
            items += dotted_items(value, f"{prefix}{key}.")
        else:
            items.append((f"{prefix}{key}", value))
    return items


def is_number(text: str) -> bool:
    """Whether :func:`parse_number` reads ``text``."""
    try:
        parse_number(text)
    except ValueError:
        return False
    return True


def _truth(path: Path, raw: dict | None, plant: PlantSpec) -> PlantSpec | None:
    """The ``[truth]`` table: the simulated plant. Keys not given are the ``[plant]``'s, and its
    ``parameters`` update the ``[plant]``'s (the truth is the design plant plus these changes)."""
    if raw is None:
        return None
    tt = _Table(path, "truth", raw)
    actuated = tt.get("actuated", list, plant.actuated)
    if actuated is not None and not all(isinstance(a, str) for a in actuated):
        raise tt.err("actuated", f"must be a list of joint names, got {actuated!r}")
    mode_family = tt.get("mode_family", str, plant.mode_family)
    if mode_family is not None and mode_family not in MODE_FAMILIES:
        raise tt.err("mode_family", f"must be one of {', '.join(MODE_FAMILIES)}, got {mode_family!r}")
    truth = PlantSpec(tt.get("model", str, plant.model), tt.get("variant", str, plant.variant),
                      tt.positive("n_modes", plant.n_modes, integer=True), tt.get("plane", str, plant.plane),
                      None if actuated is None else tuple(actuated), plant.coordinates, plant.output,
                      mode_family, _damping_ratio(tt) if "damping_ratio" in raw else plant.damping_ratio,
                      {**plant.parameters, **_parameters(tt)})
    tt.finish()
    return truth

