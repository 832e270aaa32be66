"""Simulation: the compiled loop, its configuration and its results."""

from armlab.sim.engine import METRICS, BatchResult, Run, SimConfig, simulate, simulate_batch
from armlab.sim.result import SimulationResult
from armlab.sim.status import DIVERGED, FINISHED, STATE_LIMIT, STATUS_TEXT

__all__ = [
    "DIVERGED",
    "FINISHED",
    "METRICS",
    "STATE_LIMIT",
    "STATUS_TEXT",
    "BatchResult",
    "Run",
    "SimConfig",
    "SimulationResult",
    "simulate",
    "simulate_batch",
]
