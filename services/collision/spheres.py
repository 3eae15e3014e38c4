"""Sphere models of a UR5e and its tool, read off the compiled MuJoCo model's own collision geoms.

Each sphere lives in one of the eight frames of :data:`services.kinematics.ur5e.FRAME_NAMES` (link
0 ``base`` … 6 ``wrist_3_link``; tool geoms are rigid with ``wrist_3_link`` and are put in link 6).
The covering rules are in :mod:`services.collision.cover`; every radius then grows by ``margin``.

Groups: each rigid geom is one group; the moving parts of the tool are covered twice (see below): geom
by geom open, and per moving subtree (the 2F-85 driver+coupler and spring link+follower+pad on each
side) over the closing. A rigid tool part (the 2F-85 base and mount, an open finger part) also carries
the capsule of a cylinder that contains it, a second test that a contact must pass (tight around the
side, where the spheres bulge).

The 2F-85 fingers move, and each moving subtree has two covers chosen by the grasp state
(``group_mode``): while its robot holds nothing the fingers are open (the model's reference pose, that
of the ``start`` keyframe: nothing in retamp closes them), covered geom by geom at that pose
(:data:`MODE_OPEN`); while it holds a box they may be anywhere on the closing range (:data:`MODE_HELD`).
The closing is simulated once on a copy of the model (gravity and contacts off, the finger actuator
ramped from open to closed, every step recorded); each finger geom's convex hull is taken in the
wrist-3 frame at samples ≤ 3 mm apart, the range is split into sub-ranges, and each sub-range's hull
positions are covered together (:func:`~services.collision.cover.pieces_spheres`), grown by half the
longest path a vertex runs between two samples (a rigid motion moves no interior point farther than its
farthest vertex). The open cover is grown by the farthest a vertex moves in the first
:data:`OPEN_BAND` of the closing.

Covers are cached in memory and on disk (``__pycache__/spheres-*.npz``, keyed by the robot's geometry,
the tolerances and :data:`COVER_VERSION`).

Self-collision pairs mirror MuJoCo's own filter (``mj_collision``): no pair within one body or one
weld group, none between a weld group and its parent's (unless ``filterparent`` is disabled), none
excluded by ``<exclude>``, and the contype/conaffinity bits must match. Pairs inside the wrist-3
group and its tool (both spheres in link 6) are left out: they never move relative to each other
except for the fingers, whose contacts with their own gripper are not a planning collision.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from retamp.errors import InvalidInputError
from services.collision import cover
from services.kinematics.ur5e import BODY_NAMES, JOINT_NAMES

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

DEFAULT_MARGIN = 0.001
"""Safety margin (m) added to every sphere radius (and exact capsule): two parts the model calls apart are
at least 2 mm apart in MuJoCo's geometry, twice the 1 mm penetration the trajectory validation tolerates."""
DEFAULT_EXCESS = 0.001
"""How far (m) a covering sphere may stick out beyond a capsule or cylinder it covers (before margin)."""
DEFAULT_TOOL_EXCESS = 0.005
"""The same for the 2F-85's covers over the fingers' closing range: a looser fit keeps them to a few spheres."""
RIGID_TOOL_EXCESS = 0.002
"""The excess of the covers of rigid tool parts (the 2F-85 base and mount) and of the open fingers."""
TOOL_LINK = 6
N_LINKS = 8
_KEEP_STEP = 0.003
_SUB_RANGES = (1, 2, 4)
_MAX_FINGER_SPHERES = 48
_MAX_TOOL_SPHERES = 48
_CLOSE_STEPS = 1000
_HOLD_STEPS = 300
MODE_ALWAYS, MODE_OPEN, MODE_HELD = 0, 1, 2
"""``group_mode`` values: the group counts in every state; only while its robot holds nothing (open
fingers); only while it holds a box (fingers anywhere on their closing range)."""
OPEN_BAND = 0.0005
"""How far (m) a finger vertex may be from its open position and still be inside the open cover."""


@dataclass(frozen=True)
class SphereModel:
    """Spheres of one robot in groups sorted by link; ``spheres[i] = (x, y, z, r)`` in its link's frame.

    A group is the cover of one geom (or of several geoms of one link merged into one box) and is the
    unit of the broad phase and of the self-collision filter.
    """

    spheres: Array
    group_link: IntArray
    """``(G,)`` link index of each group, non-decreasing."""
    group_start: IntArray
    """``(G + 1,)``: group ``k`` owns spheres ``[group_start[k], group_start[k + 1])``."""
    group_bodies: tuple[tuple[int, ...], ...]
    """Model body ids each group covers."""
    self_pairs: IntArray
    """``(P, 2)`` group pairs ``a < b`` that MuJoCo's filter lets collide (every sphere pair in them)."""
    margin: float
    group_capsule: Array
    """``(G,)``: for a group covering one capsule or cylinder geom, the radius plus the margin of a capsule
    on ``group_axis`` that holds the geom (a capsule geom is that capsule); 0 for every other group."""
    group_axis: Array
    """``(G, 2, 3)``: the ends of that capsule's segment in the link frame."""
    group_exact: NDArray[np.bool_]
    """``(G,)``: the capsule is the geom itself. Robot–robot and self checks then test the capsule alone;
    for a cylinder, both its capsule and its spheres must be hit. Box checks use the spheres."""
    group_mode: IntArray
    """``(G,)``: when the group counts (:data:`MODE_ALWAYS`, :data:`MODE_OPEN`, :data:`MODE_HELD`)."""

    @property
    def count(self) -> int:
        return len(self.spheres)

    @property
    def links(self) -> IntArray:
        """``(S,)`` link index of each sphere."""
        return np.repeat(self.group_link, np.diff(self.group_start))

    def _replace_bodies(self, bodies: tuple[tuple[int, ...], ...], copy: bool = False) -> SphereModel:
        c = np.copy if copy else np.asarray
        return SphereModel(
            c(self.spheres),
            self.group_link,
            self.group_start,
            bodies,
            self.self_pairs,
            self.margin,
            c(self.group_capsule),
            c(self.group_axis),
            c(self.group_exact),
            c(self.group_mode),
        )

    def active(self, holding: bool) -> NDArray[np.bool_]:
        """``(G,)``: the groups that count while the robot holds a box (``holding``) or nothing."""
        return np.asarray(self.group_mode != (MODE_OPEN if holding else MODE_HELD))

    def link_groups(self) -> IntArray:
        """``(N_LINKS + 1,)`` offsets: link ``l`` owns groups ``[r[l], r[l + 1])``."""
        return np.searchsorted(self.group_link, np.arange(N_LINKS + 1)).astype(np.int64)


def _name2id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = int(mujoco.mj_name2id(model, kind, name))
    if i < 0:
        raise InvalidInputError(f"model has no {kind.name.removeprefix('mjOBJ_').lower()} {name!r}")
    return i


def _pose(xpos: Array, xmat: Array) -> Array:
    T = np.eye(4)
    T[:3, :3] = np.asarray(xmat).reshape(3, 3)
    T[:3, 3] = xpos
    return T


def _inv(T: Array) -> Array:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _mesh_hull(model: mujoco.MjModel, mesh: int) -> Array:
    """Vertices (mesh frame = geom frame) of the convex hull MuJoCo collides with."""
    vert = model.mesh_vert[model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]]
    adr = model.mesh_graphadr[mesh]
    if adr < 0:
        return np.asarray(vert, dtype=np.float64)
    nv = int(model.mesh_graph[adr])
    ids = model.mesh_graph[adr + 2 + nv : adr + 2 + 2 * nv]
    return np.asarray(vert[ids], dtype=np.float64)


def _geom_points(model: mujoco.MjModel, g: int) -> Array:
    """Points whose convex hull contains geom ``g`` (its own frame)."""
    t, size = int(model.geom_type[g]), model.geom_size[g]
    if t == mujoco.mjtGeom.mjGEOM_MESH:
        return _mesh_hull(model, int(model.geom_dataid[g]))
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        half = np.full(3, size[0])
    elif t in (mujoco.mjtGeom.mjGEOM_CAPSULE,):
        half = np.array([size[0], size[0], size[1] + size[0]])
    elif t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        half = np.array([size[0], size[0], size[1]])
    elif t in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
        half = np.asarray(size, dtype=np.float64)
    else:
        raise InvalidInputError(f"geom {g} of type {t} cannot be covered by spheres")
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    return signs * half


def _mesh_edges(model: mujoco.MjModel, mesh: int) -> tuple[Array, IntArray]:
    """Vertices (mesh frame) and edges of the convex hull MuJoCo collides with."""
    vert = model.mesh_vert[model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]]
    adr = model.mesh_graphadr[mesh]
    if adr < 0:
        raise InvalidInputError(f"mesh {mesh} has no convex hull in the model")
    g = model.mesh_graph
    nv, nf = int(g[adr]), int(g[adr + 1])
    ids = g[adr + 2 + nv : adr + 2 + 2 * nv]
    faces = g[adr + 2 + 3 * nv + 3 * nf : adr + 2 + 3 * nv + 6 * nf].reshape(nf, 3)
    remap = np.full(len(vert), -1, dtype=np.int64)
    remap[ids] = np.arange(nv)
    return np.asarray(vert[ids], dtype=np.float64), cover.faces_edges(remap[faces])


def _geom_piece(model: mujoco.MjModel, g: int) -> cover.Piece:
    """Geom ``g`` (its own frame) as a convex piece that contains it."""
    if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_MESH:
        return _mesh_edges(model, int(model.geom_dataid[g]))
    pts = _geom_points(model, g)
    return cover.box_piece(pts.max(axis=0))


def _moved(piece: cover.Piece, T: Array) -> cover.Piece:
    return piece[0] @ T[:3, :3].T + T[:3, 3], piece[1]


def _geom_spheres(model: mujoco.MjModel, g: int, excess: float) -> Array:
    """Spheres covering a rigid geom, in its own frame."""
    t, size = int(model.geom_type[g]), model.geom_size[g]
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.array([[0.0, 0.0, 0.0, size[0]]])
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return cover.capsule_spheres(float(size[0]), float(size[1]), excess)
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return cover.cylinder_cover(float(size[0]), float(size[1]), excess)
    if t in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
        return cover.box_spheres(np.asarray(size, dtype=np.float64), excess)
    return cover.pieces_spheres([_geom_piece(model, g)], excess)


def mujoco_filters(model: mujoco.MjModel, b1: int, b2: int) -> bool:
    """Whether MuJoCo's collision filter skips every geom pair of bodies ``b1`` and ``b2`` outright."""
    if b1 == b2:
        return True
    w1, w2 = int(model.body_weldid[b1]), int(model.body_weldid[b2])
    if w1 == w2:
        return True
    p1 = int(model.body_weldid[model.body_parentid[w1]])
    p2 = int(model.body_weldid[model.body_parentid[w2]])
    filterparent = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    if filterparent and w1 != 0 and w2 != 0 and (w1 == p2 or w2 == p1):
        return True
    lo, hi = min(b1, b2), max(b1, b2)
    return bool(np.any(model.exclude_signature == (lo << 16) + hi))


def _bits_match(model: mujoco.MjModel, g1: int, g2: int) -> bool:
    return bool(
        (model.geom_contype[g1] & model.geom_conaffinity[g2]) or (model.geom_contype[g2] & model.geom_conaffinity[g1])
    )


def robot_bodies(model: mujoco.MjModel, rid: str) -> tuple[IntArray, dict[int, int]]:
    """``(link_body, link_of)``: body id of each of the 7 link bodies, and each robot body's link index."""
    link_body = np.array([_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{rid}/{n}") for n in BODY_NAMES])
    link_index = {int(b): i for i, b in enumerate(link_body)}
    link_of: dict[int, int] = {}
    for b in range(model.nbody):
        a = b
        while a not in link_index and a != 0:
            a = int(model.body_parentid[a])
        if a in link_index:
            link_of[b] = link_index[a]
    return link_body, link_of


def _finger_joints(model: mujoco.MjModel, rid: str, link_of: dict[int, int]) -> list[int]:
    arm = {_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{rid}/{n}") for n in JOINT_NAMES}
    return [j for j in range(model.njnt) if j not in arm and link_of.get(int(model.jnt_bodyid[j])) == TOOL_LINK]


def _finger_samples(model: mujoco.MjModel, rid: str, joints: list[int]) -> Array:
    """Finger qpos ``(k, len(joints))`` along a free closing of the tool's actuators, open first."""
    adr = np.array([model.jnt_qposadr[j] for j in joints])
    arm = {_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{rid}/{n}") for n in JOINT_NAMES}
    arm_act = {a for a in range(model.nu) if model.actuator_trntype[a] == 0 and model.actuator_trnid[a, 0] in arm}
    acts = [
        a
        for a in range(model.nu)
        if a not in arm_act and (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or "").startswith(f"{rid}/")
    ]
    if not acts:
        raise InvalidInputError(f"robot {rid!r} has moving tool joints but no tool actuator to sweep them with")
    sim = copy.copy(model)
    sim.opt.gravity[:] = 0.0
    sim.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    data = mujoco.MjData(sim)
    lo = sim.actuator_ctrlrange[acts, 0]
    hi = sim.actuator_ctrlrange[acts, 1]
    out = [data.qpos[adr].copy()]
    for k in range(_CLOSE_STEPS + _HOLD_STEPS):
        data.ctrl[acts] = lo + (hi - lo) * min(1.0, k / _CLOSE_STEPS)
        mujoco.mj_step(sim, data)
        out.append(data.qpos[adr].copy())
    return np.array(out)


def _signature(model: mujoco.MjModel, rid: str) -> bytes:
    """The robot's geometry: body and geom poses in their parents (not the robot's place in the scene)."""
    base = _name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{rid}/{BODY_NAMES[0]}")
    bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(f"{rid}/") and b != base]
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies]
    parts = [
        model.body_pos[bodies],
        model.body_quat[bodies],
        model.geom_size[geoms],
        model.geom_pos[geoms],
        model.geom_quat[geoms],
        model.geom_type[geoms].astype(np.float64),
        model.geom_dataid[geoms].astype(np.float64),
    ]
    return b"".join(np.ascontiguousarray(p, dtype=np.float64).tobytes() for p in parts)


def robot_sphere_model(
    model: mujoco.MjModel,
    rid: str,
    *,
    margin: float = DEFAULT_MARGIN,
    excess: float = DEFAULT_EXCESS,
    tool_excess: float = DEFAULT_TOOL_EXCESS,
) -> SphereModel:
    """The sphere model of robot ``rid`` in a model from :func:`services.scenes.builder.build`.

    Cached per robot geometry (its pose in the scene left out), margin and tolerances, in memory and
    on disk next to this module (``__pycache__``): covering the 2F-85 over its closing takes seconds.
    """
    base = _name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{rid}/{BODY_NAMES[0]}")
    key = hashlib.sha256(
        _signature(model, rid) + repr((COVER_VERSION, margin, excess, tool_excess)).encode()
    ).hexdigest()[:32]
    relative = _memory.get(key)
    if relative is None:
        relative = _load(key)
        if relative is None:
            relative = _relative(_build(model, rid, margin, excess, tool_excess), base)
            _save(key, relative)
        _memory[key] = relative
    out = _absolute(relative, base)
    for bs in out.group_bodies:
        for b in bs:
            if not (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "").startswith(f"{rid}/"):
                raise InvalidInputError(f"cached sphere model of {rid!r} does not fit the model's body order")
    return out


COVER_VERSION = 10
"""Bump when the covering changes: it keys the disk cache."""
_CACHE_DIR = Path(__file__).resolve().parent / "__pycache__"
_memory: dict[str, SphereModel] = {}


def _relative(m: SphereModel, base: int) -> SphereModel:
    """The model with body ids counted from the robot's base body (the same in every scene)."""
    bodies = tuple(tuple(b - base for b in bs) for bs in m.group_bodies)
    return m._replace_bodies(bodies)


def _absolute(m: SphereModel, base: int) -> SphereModel:
    bodies = tuple(tuple(b + base for b in bs) for bs in m.group_bodies)
    return m._replace_bodies(bodies, copy=True)


def _save(key: str, m: SphereModel) -> None:
    try:
        _CACHE_DIR.mkdir(exist_ok=True)
        lens = np.array([len(b) for b in m.group_bodies], dtype=np.int64)
        flat = np.array([b for bs in m.group_bodies for b in bs], dtype=np.int64)
        tmp = _CACHE_DIR / f"spheres-{key}.{os.getpid()}.tmp.npz"
        np.savez(
            tmp,
            spheres=m.spheres,
            group_link=m.group_link,
            group_start=m.group_start,
            lens=lens,
            flat=flat,
            self_pairs=m.self_pairs,
            margin=np.array(m.margin),
            group_capsule=m.group_capsule,
            group_axis=m.group_axis,
            group_exact=m.group_exact,
            group_mode=m.group_mode,
        )
        os.replace(tmp, _CACHE_DIR / f"spheres-{key}.npz")
    except OSError:
        pass  # a read-only install just recomputes


def _load(key: str) -> SphereModel | None:
    path = _CACHE_DIR / f"spheres-{key}.npz"
    try:
        with np.load(path) as z:
            ends = np.cumsum(z["lens"])
            flat = z["flat"].tolist()
            bodies = tuple(tuple(flat[e - n : e]) for n, e in zip(z["lens"].tolist(), ends.tolist(), strict=True))
            return SphereModel(
                np.ascontiguousarray(z["spheres"]),
                z["group_link"].astype(np.int64),
                z["group_start"].astype(np.int64),
                bodies,
                z["self_pairs"].astype(np.int64).reshape(-1, 2),
                float(z["margin"]),
                z["group_capsule"].astype(np.float64),
                z["group_axis"].astype(np.float64),
                z["group_exact"].astype(np.bool_),
                z["group_mode"].astype(np.int64),
            )
    except (OSError, KeyError, ValueError):
        return None


_ROUND = (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER)


def _build(model: mujoco.MjModel, rid: str, margin: float, excess: float, tool_excess: float) -> SphereModel:
    link_body, link_of = robot_bodies(model, rid)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    T_link_inv = [_inv(_pose(data.xpos[b], data.xmat[b])) for b in link_body]
    fingers = _finger_joints(model, rid, link_of)
    tool_body = int(link_body[TOOL_LINK])
    # a moving subtree is rooted at the topmost body with a finger joint on the way up to wrist_3
    root_of: dict[int, int] = {}
    finger_bodies = {int(model.jnt_bodyid[j]) for j in fingers}
    for b in link_of:
        a, root = b, -1
        while a not in (0, tool_body):
            if a in finger_bodies:
                root = a
            a = int(model.body_parentid[a])
        if root >= 0:
            root_of[b] = root

    geoms = [
        g
        for g in range(model.ngeom)
        if int(model.geom_bodyid[g]) in link_of and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
    # (link, bodies, spheres in link frame, (capsule radius or 0, its axis in link frame, exact), mode)
    blocks: list[tuple[int, tuple[int, ...], Array, tuple[float, Array, bool], int]] = []
    for g in geoms:
        b = int(model.geom_bodyid[g])
        if b in root_of:
            continue
        link = link_of[b]
        T = T_link_inv[link] @ _pose(data.geom_xpos[g], data.geom_xmat[g])
        if int(model.geom_type[g]) in _ROUND or link != TOOL_LINK:
            tol = excess if int(model.geom_type[g]) in _ROUND else tool_excess
            sph = cover.transform_spheres(_geom_spheres(model, g, tol), T)
            blocks.append((link, (b,), sph, _capsule(model, g, T), MODE_ALWAYS))
        else:
            sph, cyl = _tool_cover(_moved(_geom_piece(model, g), T), RIGID_TOOL_EXCESS)
            blocks.append((link, (b,), sph, cyl, MODE_ALWAYS))

    if root_of:
        fingers_blocks = _finger_blocks(model, data, rid, fingers, root_of, geoms, tool_body, tool_excess)
        blocks.extend(fingers_blocks)

    blocks.sort(key=lambda blk: blk[0])
    spheres = np.concatenate([blk[2] for blk in blocks])
    spheres[:, 3] += margin
    group_link = np.array([blk[0] for blk in blocks], dtype=np.int64)
    group_start = np.cumsum([0] + [len(blk[2]) for blk in blocks]).astype(np.int64)
    group_bodies = tuple(blk[1] for blk in blocks)
    pairs = _self_pairs(model, group_link, group_bodies)
    capsules = np.array([blk[3][0] + margin if blk[3][0] > 0.0 else 0.0 for blk in blocks])
    axes = np.array([blk[3][1] for blk in blocks]).reshape(-1, 2, 3)
    exact = np.array([blk[3][2] for blk in blocks], dtype=np.bool_)
    modes = np.array([blk[4] for blk in blocks], dtype=np.int64)
    return SphereModel(
        np.ascontiguousarray(spheres),
        group_link,
        group_start,
        group_bodies,
        pairs,
        margin,
        capsules,
        axes,
        exact,
        modes,
    )


def _tool_cover(piece: cover.Piece, excess: float) -> tuple[Array, tuple[float, Array, bool]]:
    """Spheres and a containing capsule of a rigid tool part (a mesh or box, link frame).

    The spheres are the tighter (:func:`~services.collision.cover.support_excess`) of the part's own
    cover and the cover of its containing cylinder; the capsule is that cylinder's (side tight).
    """
    verts = piece[0]
    own = cover.pieces_spheres([piece], excess, max_spheres=_MAX_TOOL_SPHERES, tight=True)
    ends, radius = cover.containing_cylinder(verts)
    axis = ends[1] - ends[0]
    half = float(np.linalg.norm(axis)) / 2.0
    z = axis / max(2.0 * half, 1e-12)
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = ends.mean(axis=0)
    cyl = cover.transform_spheres(cover.cylinder_cover(radius, max(half, 1e-6), excess), T)
    best = min((own, cyl), key=lambda c: cover.support_excess(c, verts))
    return best, (radius, ends, False)


def _capsule(model: mujoco.MjModel, g: int, T: Array) -> tuple[float, Array, bool]:
    """(radius, axis ends in the link frame, exact) of a capsule holding geom ``g`` (radius 0: none).

    A capsule geom is its own; a cylinder lies in the capsule of its radius on its axis between the end
    discs' centres.
    """
    t, size = int(model.geom_type[g]), model.geom_size[g]
    if t not in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
        return 0.0, np.zeros((2, 3)), False
    ends = np.array([[0.0, 0.0, -size[1]], [0.0, 0.0, size[1]]]) @ T[:3, :3].T + T[:3, 3]
    return float(size[0]), ends, t == mujoco.mjtGeom.mjGEOM_CAPSULE


def _finger_blocks(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    rid: str,
    fingers: list[int],
    root_of: dict[int, int],
    geoms: list[int],
    tool_body: int,
    excess: float,
) -> list[tuple[int, tuple[int, ...], Array, tuple[float, Array, bool], int]]:
    """Groups of the moving subtrees: one per geom open, one per subtree over a free closing (module doc).

    Of the recorded steps, a sample is kept whenever some vertex has moved ``_KEEP_STEP`` since the
    last kept one; the closing cover is grown by half the longest path a vertex runs between two kept
    samples (a rigid motion moves no interior point farther than the farthest vertex).
    """
    samples = _finger_samples(model, rid, fingers)
    adr = np.array([model.jnt_qposadr[j] for j in fingers])
    local = {g: _geom_piece(model, g) for g in geoms if int(model.geom_bodyid[g]) in root_of}
    out: list[tuple[int, tuple[int, ...], Array, tuple[float, Array, bool], int]] = []
    for root in sorted(set(root_of.values())):
        mine = [g for g in local if root_of[int(model.geom_bodyid[g])] == root]
        if not mine:
            continue
        poses: list[list[Array]] = []
        for q in samples:
            data.qpos[adr] = q
            mujoco.mj_kinematics(model, data)
            T_tool = _inv(_pose(data.xpos[tool_body], data.xmat[tool_body]))
            poses.append([T_tool @ _pose(data.geom_xpos[g], data.geom_xmat[g]) for g in mine])
        track = np.stack(
            [np.concatenate([_moved(local[g], T)[0] for g, T in zip(mine, P, strict=True)]) for P in poses]
        )
        kept = [0]
        path = np.zeros(track.shape[1])
        slack = 0.0
        for k in range(1, len(track)):
            path += np.linalg.norm(track[k] - track[k - 1], axis=1)
            if np.linalg.norm(track[k] - track[kept[-1]], axis=1).max() >= _KEEP_STEP or k == len(track) - 1:
                slack = max(slack, float(path.max()) / 2.0)
                path[:] = 0.0
                kept.append(k)
        bodies = tuple(sorted({int(model.geom_bodyid[g]) for g in mine}))
        moved = np.linalg.norm(track - track[0], axis=2).max(axis=1)
        beyond = moved > OPEN_BAND
        band = float(moved[: int(np.argmax(beyond)) if beyond.any() else len(moved)].max())
        for gi, g in enumerate(mine):  # open: each geom its own group, with its containing capsule
            sph, (radius, ends, _) = _tool_cover(_moved(local[g], poses[0][gi]), RIGID_TOOL_EXCESS)
            sph[:, 3] += band
            out.append((TOOL_LINK, (int(model.geom_bodyid[g]),), sph, (radius + band, ends, False), MODE_OPEN))
        best: Array | None = None
        for n_sub in _SUB_RANGES:
            # consecutive sub-ranges of the closing (sharing their end samples), each covered on its own
            cuts = np.linspace(0, len(kept) - 1, n_sub + 1).round().astype(int)
            parts = []
            for a, b in itertools.pairwise(cuts):
                for gi, g in enumerate(mine):  # each geom on its own: their union is not convex
                    pieces = [_moved(local[g], poses[k][gi]) for k in kept[a : b + 1]]
                    parts.append(cover.pieces_spheres(pieces, excess, slack=slack, max_slabs=6, max_spheres=10))
            candidate = np.concatenate(parts)
            if len(candidate) <= _MAX_FINGER_SPHERES and (
                best is None or cover.union_volume(candidate) < cover.union_volume(best)
            ):
                best = candidate
        assert best is not None
        out.append((TOOL_LINK, bodies, best, (0.0, np.zeros((2, 3)), False), MODE_HELD))
    data.qpos[adr] = samples[0]
    mujoco.mj_kinematics(model, data)
    return out


def _self_pairs(model: mujoco.MjModel, group_link: IntArray, group_bodies: tuple[tuple[int, ...], ...]) -> IntArray:
    """Group pairs on different links where MuJoCo checks at least one body pair (conservative)."""
    out: list[tuple[int, int]] = []
    for a in range(len(group_link)):
        for b in range(a + 1, len(group_link)):
            if group_link[a] == group_link[b]:
                continue
            if any(
                not mujoco_filters(model, ba, bb) and _bodies_bits_match(model, ba, bb)
                for ba in group_bodies[a]
                for bb in group_bodies[b]
            ):
                out.append((a, b))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def _bodies_bits_match(model: mujoco.MjModel, b1: int, b2: int) -> bool:
    g1 = [g for g in range(model.body_geomadr[b1], model.body_geomadr[b1] + model.body_geomnum[b1])]
    g2 = [g for g in range(model.body_geomadr[b2], model.body_geomadr[b2] + model.body_geomnum[b2])]
    return any(_bits_match(model, x, y) for x in g1 for y in g2)
