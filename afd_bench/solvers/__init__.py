"""Solvers: turn a task (domain, feature subset, demonstrations, budget) into a policy."""

from afd_bench.solvers.base import (
    Budget,
    CurvePoint,
    EvalSettings,
    LearnResult,
    Policy,
    Solver,
    Task,
)

__all__ = ["Budget", "CurvePoint", "EvalSettings", "LearnResult", "Policy", "Solver", "Task"]
