"""Executing plans in MuJoCo, dropping objects (thesis Algorithm 1) and the re-planning state g¹."""

from services.simulation.drops import (
    REST_ANGULAR,
    REST_LINEAR,
    REST_WINDOW_S,
    SETTLE_TIMEOUT_S,
    DropResult,
    SimulationError,
    choose_drop_steps,
    drop,
    drops,
    ee_velocity,
)
from services.simulation.executor import Executor, build_sim_model
from services.simulation.replan_state import NewConfiguration, new_configuration, object_states

__all__ = [
    "REST_ANGULAR",
    "REST_LINEAR",
    "REST_WINDOW_S",
    "SETTLE_TIMEOUT_S",
    "DropResult",
    "Executor",
    "NewConfiguration",
    "SimulationError",
    "build_sim_model",
    "choose_drop_steps",
    "drop",
    "drops",
    "ee_velocity",
    "new_configuration",
    "object_states",
]
