"""Simulation: the compiled loop, its configuration and its results."""

from armlab.sim.engine import METRICS, BatchResult, Run, SimConfig, simulate, simulate_batch
from armlab.sim.result import SimulationResult

__all__ = [
    "METRICS",
    "BatchResult",
    "Run",
    "SimConfig",
    "SimulationResult",
    "simulate",
    "simulate_batch",
]
