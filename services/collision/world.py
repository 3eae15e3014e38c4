"""The collision world of a scene, packed in flat float64/int64 arrays that numba code reads directly.

A :class:`World` holds, for ``R`` robots (padded to the largest sphere/group count):

- the sphere models (:mod:`services.collision.spheres`) in link frames, grouped, with local bounding
  spheres and capsules per group (a capsule geom's group carries the exact capsule), bounding spheres
  per link, the self-collision group pairs that mirror MuJoCo's filter, and each group's mode (the
  2F-85 fingers have an open cover for a robot that holds nothing and a closing-range one for a robot
  that holds a box);
- each robot's mount pose, its EE frame in the flange frame, and a configuration-free reach sphere
  (centre on the shoulder-pan axis, radius bounding every sphere) for the arm-level broad phase;
- static oriented boxes: the floor (a 1 m thick slab under z = 0), the obstacles, and for every
  object a box at its start pose and one at its goal pose; a box counts at time ``t`` when
  ``box_on[b]`` and ``box_t0[b] <= t <= box_t1[b]`` (goal boxes start off: ``t0 = +inf``);
- ``box_min_link[r, b]``: robot ``r`` tests box ``b`` only with links ``>= box_min_link`` (its held
  box counts as link 7); ``IGNORE`` skips the box. The boxes a robot's base stands on (its mount, the
  floor under it) are ignored for links 0–1: the shoulder capsule hovers 3 mm above the mounting face
  and only turns about its normal, which a 2 mm margin would flag everywhere;
- the held box of each robot: ``held_on[r]``, its pose in the EE frame ``held_pose[r]`` and half extents
  ``held_h[r]``. The holder's link 6 (wrist 3 and the tool) never collides with its own held box;
- scratch buffers for the kernels (a world is not to be shared between threads).

The arrays may be edited in place between checks (e.g. ``box_on``, ``held_*``) by code that knows what
it changes; the helpers :func:`set_held`, :func:`set_ignored` and :func:`set_box_interval` do the
common edits (a planner holding an object: ``set_held`` for the holder, the object's start box off or
time-limited with ``set_box_interval``, its goal box on from the place time; ``set_ignored`` for the
object a robot is about to grasp).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from retamp.errors import InvalidInputError
from schemas import SceneConfig
from services.collision.spheres import (
    DEFAULT_EXCESS,
    DEFAULT_MARGIN,
    DEFAULT_TOOL_EXCESS,
    N_LINKS,
    SphereModel,
    robot_sphere_model,
)
from services.kinematics.frames import ee_in_flange, mount_matrix, pose_matrix
from services.kinematics.ur5e import LOCAL_FRAMES

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

IGNORE = 99
"""``box_min_link`` value that makes a robot skip a box entirely."""
HELD_LINK = 7
"""The link index the held box counts as in ``box_min_link``."""
FLOOR_HALF = (1000.0, 1000.0, 0.5)
DEFAULT_FRACTION = 0.5
""":func:`~services.collision.kernels.motion_valid` checks states so close that no sphere moves more
than this fraction of its radius (at least :data:`STEP_RADIUS_FLOOR`) between two of them."""
STEP_RADIUS_FLOOR = 0.02
"""Smallest radius (m) the motion sub-step spacing is scaled to. The 2F-85's finger spheres are ~5 mm: scaled
to their own radius a motion would need five times the states of a vacuum tool's (~20 per grid step, where
the trajectory validation replays 4). The arm's and the vacuum tool's spheres are all larger."""
SUPPORT_DISTANCE = 0.01
"""A box whose top is within this distance (m) of a robot's base origin, under it, supports the robot."""
KIND_FLOOR, KIND_OBSTACLE, KIND_OBJECT = 0, 1, 2


class World(NamedTuple):
    """Everything the kernels read; see the module docstring. ``R`` robots, ``S``/``G`` padded."""

    n_robots: int
    mount: Array  # (R, 4, 4) world pose of the mount frame
    ee_flange: Array  # (R, 4, 4) EE frame in the flange (link 7) frame
    sph: Array  # (R, S, 4) spheres in their link frames
    n_sph: IntArray  # (R,)
    grp_start: IntArray  # (R, G + 1) sphere ranges of the groups (padded with n_sph)
    grp_link: IntArray  # (R, G)
    grp_bound: Array  # (R, G, 4) local bounding sphere of each group
    grp_seg: Array  # (R, G, 2, 3) local segment whose capsule of radius grp_rho holds the group
    grp_rho: Array  # (R, G)
    grp_chain: BoolArray  # (R, G) equal spheres on a line, the first and the last at its ends
    grp_cap: Array  # (R, G) radius of a capsule on grp_seg holding the group's geom (margin in), 0: none
    grp_exact: BoolArray  # (R, G) that capsule is the geom itself
    grp_mode: IntArray  # (R, G) when the group counts: spheres.MODE_ALWAYS / MODE_OPEN / MODE_HELD
    n_grp: IntArray  # (R,)
    link_grp: IntArray  # (R, 9) group ranges of the links
    link_bound: Array  # (R, 8, 4) local bounding sphere of each link (radius < 0: no spheres)
    self_pairs: IntArray  # (R, P, 2) group pairs checked for self-collision
    n_self: IntArray  # (R,)
    lever: Array  # (R, S, 6) |sphere displacement| <= sum_j |dq_j| * lever[.., j]
    step_radius: Array  # (R, S) radius that scales motion sub-steps: max(radius, STEP_RADIUS_FLOOR)
    chain: Array  # (8,) |link origin - parent origin| (for lever bounds of held boxes)
    shoulder: Array  # (R, 3) world position of the shoulder-pan axis point (link 1 origin)
    reach: Array  # (R,) radius around ``shoulder`` that holds every sphere in any configuration
    box_c: Array  # (B, 3)
    box_rot: Array  # (B, 3, 3) columns: box axes in world
    box_h: Array  # (B, 3)
    box_sphere: Array  # (B, 4) bounding sphere of each box
    box_on: BoolArray  # (B,)
    box_t0: Array  # (B,)
    box_t1: Array  # (B,)
    box_kind: IntArray  # (B,)
    box_min_link: IntArray  # (R, B)
    held_on: BoolArray  # (R,)
    held_pose: Array  # (R, 4, 4) held box pose in the EE frame
    held_h: Array  # (R, 3)
    fraction: float
    # scratch
    frames: Array  # (R, 9, 4, 4): slot 0 the mount, slot l + 1 link l (world poses)
    wsph: Array  # (R, S, 4)
    wgrp: Array  # (R, G, 4)
    wseg: Array  # (R, G, 2, 3) world segments of the groups
    seg_stamp: IntArray  # (R,) stamp of the last placement of a robot's segments
    wlink: Array  # (R, 8, 4)
    placed: IntArray  # (R, G) stamp of the last placement of a group's spheres
    stamp: IntArray  # (1,)
    held_c: Array  # (R, 3) world centre of the held box (valid after a check placed it)
    held_rot: Array  # (R, 3, 3) its world axes
    held_hw: Array  # (R, 3) its half extents
    held_now: BoolArray  # (R,) whether a held box is placed for the current check


class WorldInfo(NamedTuple):
    """Names for the indices of a :class:`World`."""

    robots: tuple[str, ...]
    boxes: tuple[str, ...]
    object_start: dict[str, int]
    object_goal: dict[str, int]
    models: tuple[SphereModel, ...]


def _bound(spheres: Array) -> Array:
    """A sphere containing every sphere of ``spheres`` (centre: their bounding box centre)."""
    if len(spheres) == 0:
        return np.array([0.0, 0.0, 0.0, -1.0])
    lo = (spheres[:, :3] - spheres[:, 3:]).min(axis=0)
    hi = (spheres[:, :3] + spheres[:, 3:]).max(axis=0)
    c = (lo + hi) / 2.0
    r = float((np.linalg.norm(spheres[:, :3] - c, axis=1) + spheres[:, 3]).max())
    return np.array([*c, r])


def _capsule(spheres: Array) -> tuple[Array, float]:
    """A segment (principal axis of the centres) and radius whose capsule contains every sphere."""
    c, r = spheres[:, :3], spheres[:, 3]
    mean = c.mean(axis=0)
    if len(c) == 1 or np.ptp(c, axis=0).max() < 1e-12:
        return np.stack([mean, mean]), float((np.linalg.norm(c - mean, axis=1) + r).max())
    d = np.linalg.svd(c - mean, full_matrices=False)[2][0]
    t = (c - mean) @ d
    p0, p1 = mean + t.min() * d, mean + t.max() * d
    u = np.clip((c - p0) @ (p1 - p0) / float((p1 - p0) @ (p1 - p0)), 0.0, 1.0)
    dist = np.linalg.norm(c - (p0 + u[:, None] * (p1 - p0)), axis=1)
    return np.stack([p0, p1]), float((dist + r).max() + 1e-12)


def _segment_bound(spheres: Array, seg: Array) -> float:
    """Radius of the capsule on segment ``seg`` ``(2, 3)`` that contains every sphere."""
    p0, d = seg[0], seg[1] - seg[0]
    u = np.clip((spheres[:, :3] - p0) @ d / max(float(d @ d), 1e-18), 0.0, 1.0)
    dist = np.linalg.norm(spheres[:, :3] - (p0 + u[:, None] * d), axis=1)
    return float((dist + spheres[:, 3]).max()) + 1e-9


def _is_chain(spheres: Array) -> bool:
    """Equal spheres whose centres lie on the segment from the first centre to the last one."""
    if len(spheres) < 2 or np.ptp(spheres[:, 3]) > 0.0:
        return False
    a, b = spheres[0, :3], spheres[-1, :3]
    d = b - a
    L2 = float(d @ d)
    if L2 < 1e-18:
        return False
    u = (spheres[:, :3] - a) @ d / L2
    off = np.linalg.norm(spheres[:, :3] - (a + u[:, None] * d), axis=1)
    return bool(np.all(off < 1e-12) and np.all(u >= -1e-12) and np.all(u <= 1.0 + 1e-12))


def _point_box_distance(p: Array, c: Array, R: Array, h: Array) -> float:
    local = R.T @ (p - c)
    return float(np.linalg.norm(local - np.clip(local, -h, h)))


def build_world(
    scene: SceneConfig,
    model: mujoco.MjModel | None = None,
    *,
    margin: float = DEFAULT_MARGIN,
    excess: float = DEFAULT_EXCESS,
    tool_excess: float = DEFAULT_TOOL_EXCESS,
    fraction: float = DEFAULT_FRACTION,
) -> tuple[World, WorldInfo]:
    """The collision world of ``scene``; ``model`` (from ``build(scene, visual=False)``) is built if absent."""
    if model is None:
        from services.scenes.builder import build

        model = build(scene, visual=False)
    if not 0.0 < fraction <= 1.0:
        raise InvalidInputError(f"fraction is {fraction}; allowed range is (0, 1]")
    models = tuple(
        robot_sphere_model(model, r.id, margin=margin, excess=excess, tool_excess=tool_excess) for r in scene.robots
    )
    R = len(models)
    S = max(m.count for m in models)
    G = max(len(m.group_link) for m in models)
    P = max(1, max(len(m.self_pairs) for m in models))
    chain = np.linalg.norm(LOCAL_FRAMES[:, :3, 3], axis=1)

    sph = np.zeros((R, S, 4))
    n_sph = np.zeros(R, dtype=np.int64)
    grp_start = np.zeros((R, G + 1), dtype=np.int64)
    grp_link = np.full((R, G), N_LINKS, dtype=np.int64)
    grp_bound = np.zeros((R, G, 4))
    grp_bound[:, :, 3] = -1.0
    grp_seg = np.zeros((R, G, 2, 3))
    grp_rho = np.zeros((R, G))
    grp_chain = np.zeros((R, G), dtype=np.bool_)
    grp_cap = np.zeros((R, G))
    grp_exact = np.zeros((R, G), dtype=np.bool_)
    grp_mode = np.zeros((R, G), dtype=np.int64)
    n_grp = np.zeros(R, dtype=np.int64)
    link_grp = np.zeros((R, N_LINKS + 1), dtype=np.int64)
    link_bound = np.zeros((R, N_LINKS, 4))
    link_bound[:, :, 3] = -1.0
    self_pairs = np.zeros((R, P, 2), dtype=np.int64)
    n_self = np.zeros(R, dtype=np.int64)
    lever = np.zeros((R, S, 6))
    reach = np.zeros(R)
    mount = np.zeros((R, 4, 4))
    ee_flange = np.zeros((R, 4, 4))
    shoulder = np.zeros((R, 3))
    for r, (robot, m) in enumerate(zip(scene.robots, models, strict=True)):
        n = m.count
        sph[r, :n] = m.spheres
        n_sph[r] = n
        g = len(m.group_link)
        n_grp[r] = g
        grp_start[r, : g + 1] = m.group_start
        grp_start[r, g + 1 :] = n
        grp_link[r, :g] = m.group_link
        grp_mode[r, :g] = m.group_mode
        for k in range(g):
            grp_bound[r, k] = _bound(m.spheres[m.group_start[k] : m.group_start[k + 1]])
            grp_seg[r, k], grp_rho[r, k] = _capsule(m.spheres[m.group_start[k] : m.group_start[k + 1]])
            if m.group_capsule[k] > 0.0:  # the geom's capsule: its segment also bounds the spheres
                cs = m.spheres[m.group_start[k] : m.group_start[k + 1]]
                grp_seg[r, k] = m.group_axis[k]
                grp_rho[r, k] = _segment_bound(cs, m.group_axis[k])
                grp_cap[r, k] = m.group_capsule[k]
                grp_exact[r, k] = m.group_exact[k]
            grp_chain[r, k] = _is_chain(m.spheres[m.group_start[k] : m.group_start[k + 1]])
        link_grp[r] = m.link_groups()
        links = m.links
        for link in range(N_LINKS):
            link_bound[r, link] = _bound(m.spheres[links == link])
        self_pairs[r, : len(m.self_pairs)] = m.self_pairs
        n_self[r] = len(m.self_pairs)
        dist_local = np.linalg.norm(m.spheres[:, :3], axis=1)
        for s in range(n):
            k = int(links[s])
            for j in range(6):  # joint j turns link j + 1 and everything after it
                if k >= j + 1:
                    lever[r, s, j] = chain[j + 2 : k + 1].sum() + dist_local[s]
        reach[r] = float((lever[r, :n, 0] + m.spheres[:, 3]).max())
        mount[r] = mount_matrix(robot)
        ee_flange[r] = ee_in_flange(robot.end_effector)
        shoulder[r] = (mount[r] @ LOCAL_FRAMES[0] @ LOCAL_FRAMES[1])[:3, 3]

    names: list[str] = []
    centres: list[Array] = []
    rots: list[Array] = []
    halves: list[Array] = []
    kinds: list[int] = []
    on: list[bool] = []
    t0: list[float] = []
    if scene.floor:
        names.append("floor")
        centres.append(np.array([0.0, 0.0, -FLOOR_HALF[2]]))
        rots.append(np.eye(3))
        halves.append(np.array(FLOOR_HALF))
        kinds.append(KIND_FLOOR)
        on.append(True)
        t0.append(-math.inf)
    for ob in scene.obstacles:
        T = pose_matrix(ob.pose)
        names.append(f"obstacle/{ob.name}")
        centres.append(T[:3, 3])
        rots.append(T[:3, :3])
        halves.append(np.array(ob.size) / 2.0)
        kinds.append(KIND_OBSTACLE)
        on.append(True)
        t0.append(-math.inf)
    object_start: dict[str, int] = {}
    object_goal: dict[str, int] = {}
    for obj in scene.objects:
        for label, pose, index, active in (
            ("start", obj.start, object_start, obj.held_by is None),
            ("goal", obj.goal, object_goal, False),
        ):
            T = pose_matrix(pose)
            index[obj.id] = len(names)
            names.append(f"object/{obj.id}/{label}")
            centres.append(T[:3, 3])
            rots.append(T[:3, :3])
            halves.append(np.array(obj.size) / 2.0)
            kinds.append(KIND_OBJECT)
            on.append(active)
            t0.append(-math.inf if label == "start" else math.inf)
    B = len(names)
    box_c = np.array(centres).reshape(B, 3)
    box_rot = np.array(rots).reshape(B, 3, 3)
    box_h = np.array(halves).reshape(B, 3)
    box_min_link = np.zeros((R, B), dtype=np.int64)
    for r, robot in enumerate(scene.robots):
        base = mount[r][:3, 3]
        for b in range(B):
            mounted = robot.mount is not None and names[b] == f"obstacle/{robot.mount}"
            near = _point_box_distance(base, box_c[b], box_rot[b], box_h[b]) <= SUPPORT_DISTANCE
            top = box_c[b, 2] + float(np.abs(box_rot[b][2]) @ box_h[b])
            under = abs(base[2] - top) <= SUPPORT_DISTANCE  # the base stands on it, not beside it
            if mounted or (kinds[b] != KIND_OBJECT and near and under):
                box_min_link[r, b] = 2

    held_on = np.zeros(R, dtype=np.bool_)
    held_pose = np.tile(np.eye(4), (R, 1, 1))
    held_h = np.zeros((R, 3))
    rindex = {r.id: i for i, r in enumerate(scene.robots)}
    for obj in scene.objects:
        if obj.held_by is not None and obj.grasp is not None:
            r = rindex[obj.held_by]
            held_on[r] = True
            held_pose[r] = pose_matrix(obj.grasp)
            held_h[r] = np.array(obj.size) / 2.0

    world = World(
        n_robots=R,
        mount=mount,
        ee_flange=ee_flange,
        sph=sph,
        n_sph=n_sph,
        grp_start=grp_start,
        grp_link=grp_link,
        grp_bound=grp_bound,
        grp_seg=grp_seg,
        grp_rho=grp_rho,
        grp_chain=grp_chain,
        grp_cap=grp_cap,
        grp_exact=grp_exact,
        grp_mode=grp_mode,
        n_grp=n_grp,
        link_grp=link_grp,
        link_bound=link_bound,
        self_pairs=self_pairs,
        n_self=n_self,
        lever=lever,
        step_radius=np.maximum(sph[:, :, 3], STEP_RADIUS_FLOOR),
        chain=chain,
        shoulder=shoulder,
        reach=reach,
        box_c=np.ascontiguousarray(box_c),
        box_rot=np.ascontiguousarray(box_rot),
        box_h=np.ascontiguousarray(box_h),
        box_sphere=np.column_stack([box_c, np.linalg.norm(box_h, axis=1)]),
        box_on=np.array(on, dtype=np.bool_),
        box_t0=np.array(t0, dtype=np.float64),
        box_t1=np.full(B, math.inf),
        box_kind=np.array(kinds, dtype=np.int64),
        box_min_link=box_min_link,
        held_on=held_on,
        held_pose=held_pose,
        held_h=held_h,
        fraction=float(fraction),
        frames=_frames_scratch(mount),
        wsph=np.zeros((R, S, 4)),
        wgrp=np.zeros((R, G, 4)),
        wseg=np.zeros((R, G, 2, 3)),
        seg_stamp=np.full(R, -1, dtype=np.int64),
        wlink=np.zeros((R, N_LINKS, 4)),
        placed=np.full((R, G), -1, dtype=np.int64),
        stamp=np.zeros(1, dtype=np.int64),
        held_c=np.zeros((R, 3)),
        held_rot=np.tile(np.eye(3), (R, 1, 1)),
        held_hw=np.zeros((R, 3)),
        held_now=np.zeros(R, dtype=np.bool_),
    )
    info = WorldInfo(
        robots=tuple(r.id for r in scene.robots),
        boxes=tuple(names),
        object_start=object_start,
        object_goal=object_goal,
        models=models,
    )
    return world, info


def _frames_scratch(mount: Array) -> Array:
    out = np.zeros((len(mount), N_LINKS + 1, 4, 4))
    out[:, 0] = mount
    return out


def set_held(world: World, r: int, T_ee_box: Array | None, half: Array | None = None) -> None:
    """Make robot ``r`` hold a box at pose ``T_ee_box`` (EE frame) with half extents ``half``, or nothing."""
    if T_ee_box is None:
        world.held_on[r] = False
        return
    if half is None:
        raise InvalidInputError("a held box needs its half extents")
    world.held_pose[r] = np.asarray(T_ee_box, dtype=np.float64)
    world.held_h[r] = np.asarray(half, dtype=np.float64)
    world.held_on[r] = True


def set_ignored(world: World, r: int, b: int, ignored: bool = True) -> None:
    """Let robot ``r`` ignore static box ``b`` (e.g. the object it is about to grasp), or test it again."""
    world.box_min_link[r, b] = IGNORE if ignored else 0


def set_box_interval(world: World, b: int, t0: float, t1: float = math.inf) -> None:
    """Let static box ``b`` exist only for ``t0 <= t <= t1`` (and switch it on)."""
    world.box_t0[b] = t0
    world.box_t1[b] = t1
    world.box_on[b] = True
