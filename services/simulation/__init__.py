"""Executing plans in MuJoCo, dropping objects (thesis Algorithm 1) and the re-planning state g¹."""

from services.simulation.executor import Executor, build_sim_model

__all__ = ["Executor", "build_sim_model"]
