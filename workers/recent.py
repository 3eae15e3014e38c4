"""The trajectories a worker process planned last, so that a drop from one of them reads no file back.

A trajectory is handed out only when its digest matches the one the index holds for its plan (the first
stored version of a plan wins, and another worker may have stored it first); otherwise the caller reads
the stored file.
"""

from __future__ import annotations

from collections import OrderedDict

from schemas.records import PlanRecord
from schemas.trajectory import Trajectory
from services.dataset.arrow import trajectory_sha256

CAPACITY = 16


class RecentTrajectories:
    """At most ``capacity`` trajectories by plan id, the least recently put dropped first."""

    def __init__(self, capacity: int = CAPACITY) -> None:
        if capacity < 1:
            raise ValueError(f"capacity is {capacity}; it must be at least 1")
        self.capacity = capacity
        self._items: OrderedDict[str, Trajectory] = OrderedDict()

    def put(self, plan_id: str, trajectory: Trajectory) -> None:
        self._items[plan_id] = trajectory
        self._items.move_to_end(plan_id)
        while len(self._items) > self.capacity:
            self._items.popitem(last=False)

    def get(self, plan: PlanRecord) -> Trajectory | None:
        """The stored plan's trajectory if this process holds the very one the index describes, else None."""
        trajectory = self._items.pop(plan.plan_id, None)
        if trajectory is None or plan.sha256 is None or trajectory_sha256(trajectory) != plan.sha256:
            return None
        return trajectory

    def __len__(self) -> int:
        return len(self._items)
