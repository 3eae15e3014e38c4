"""The trajectory of a plan on the fixed time grid: joints, end-effector and object poses, who holds what.

A plain numpy record (not a pydantic model): planning produces it, simulation replays it, the store
writes it to Parquet (its Arrow schema is derived in services/dataset/arrow.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
NOT_HELD = -1


@dataclass(frozen=True)
class Trajectory:
    """Arrays over the grid ``t = 0 … T-1`` (one step apart; a step lasts ``scene.time_step_s``).

    ``q``: (T, R, 6) joint angles; ``ee``: (T, R, 7) end-effector pose (x, y, z, qw, qx, qy, qz);
    ``objects``: (T, O, 7) object poses; ``held``: (T, R) index of the object each robot holds, or -1.
    """

    robot_ids: tuple[str, ...]
    object_ids: tuple[str, ...]
    q: Array
    ee: Array
    objects: Array
    held: NDArray[np.int64]

    def __post_init__(self) -> None:
        T, R = self.q.shape[:2]
        n_obj = len(self.object_ids)
        expected = {"q": (T, R, 6), "ee": (T, R, 7), "objects": (T, n_obj, 7), "held": (T, R)}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"trajectory {name} has shape {getattr(self, name).shape}; expected {shape}")
        if len(self.robot_ids) != R:
            raise ValueError(f"{len(self.robot_ids)} robot ids for {R} robots in q")

    @property
    def steps(self) -> int:
        return int(self.q.shape[0])

    @property
    def makespan(self) -> int:
        """Steps until the last robot is home: the index of the last grid point."""
        return self.steps - 1

    def holding_steps(self) -> NDArray[np.int64]:
        """The steps at which at least one robot holds an object (where drops can happen)."""
        return np.flatnonzero((self.held >= 0).any(axis=1)).astype(np.int64)
