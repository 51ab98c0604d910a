"""Closed-loop simulation, scenarios, metrics, result files and figures."""

from umsctl.simulation.simulator import INTEGRATORS, SimulationResult, SimulationSettings, simulate

__all__ = ["simulate", "SimulationSettings", "SimulationResult", "INTEGRATORS"]
