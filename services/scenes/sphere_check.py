"""The motion planner's sphere model (:mod:`services.collision`) asked what the scene sampler needs to know.

ST-RRT* plans on the conservative sphere model, so a grasp or place whose approach pose that model calls
in collision cannot be reached by the planner even when MuJoCo's exact geometry finds it free. The sampler
asks the same question the planner asks: one robot alone (the others move), the boxes at their starts,
the box it is about to take (or holds) not an obstacle for it, optionally holding that box.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig

Array = NDArray[np.float64]


class SphereCheck:
    """Free-state queries of one robot alone on the sphere model of a scene (boxes at their starts)."""

    def __init__(self, scene: SceneConfig, model: mujoco.MjModel) -> None:
        from services.collision.kernels import empty_timeline
        from services.collision.world import build_world

        self.scene = scene
        self.world, self.info = build_world(scene, model)
        self.timeline = empty_timeline(self.world, 1)
        self.object_ids = [o.id for o in scene.objects]

    def free(self, r: int, q: Array, k: int, rel: Array | None = None) -> bool:
        """Whether robot ``r`` at ``q`` is free, object ``k`` ignored, holding it at pose ``rel`` in the EE
        frame when ``rel`` is given."""
        from services.collision.kernels import state_valid
        from services.collision.world import IGNORE, set_held

        world, oid = self.world, self.object_ids[k]
        boxes = [b for b in (self.info.object_start.get(oid), self.info.object_goal[oid]) if b is not None]
        saved = [int(world.box_min_link[r, b]) for b in boxes]
        half = np.asarray(self.scene.objects[k].size, dtype=np.float64) / 2
        set_held(world, r, rel, half if rel is not None else None)
        for b in boxes:
            world.box_min_link[r, b] = IGNORE
        try:
            q = np.ascontiguousarray(q, dtype=np.float64)
            return bool(state_valid(world, r, q, 0.0, self.timeline))
        finally:
            for b, v in zip(boxes, saved, strict=True):
                world.box_min_link[r, b] = v
            set_held(world, r, None)
