"""Where the collision core's false alarms come from: per firing pair, how often and how far apart in MuJoCo.

On random states of a scene (:func:`services.collision.validation.sample_states`) it takes the states the
sphere model calls colliding while MuJoCo has no counted contact, finds which parts of the model fire
(link against the floor, an obstacle or an object; self pairs and robot pairs by group) and, for self and
robot pairs, MuJoCo's distance between the geoms of the two groups (``mj_geomDistance``): a few mm is the
margin and the covers' excess, tens of mm a cover that bulges. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import collections
import json

import mujoco
import numpy as np

from schemas import SceneConfig
from services.collision.kernels import _pt_seg_d2, _seg_seg_d2, check_batch, robot_spheres, world_frames
from services.collision.spheres import SphereModel
from services.collision.validation import MujocoChecker, sample_states
from services.collision.world import KIND_FLOOR, KIND_OBSTACLE, World, WorldInfo, build_world
from services.scenes.builder import build
from services.scenes.sampling import sample

Array = np.ndarray


def _group_name(model: mujoco.MjModel, m: SphereModel, g: int) -> str:
    names = [
        (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "?").split("/", 1)[-1] for b in m.group_bodies[g]
    ]
    return "+".join(names)


def _geoms(model: mujoco.MjModel, bodies: tuple[int, ...]) -> list[int]:
    return [
        g
        for b in bodies
        for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])
        if model.geom_contype[g] or model.geom_conaffinity[g]
    ]


def _gap(model: mujoco.MjModel, data: mujoco.MjData, a: list[int], b: list[int]) -> float:
    fromto = np.zeros(6)
    return min(mujoco.mj_geomDistance(model, data, x, y, 0.2, fromto) for x in a for y in b)


Bodies = tuple[int, ...]


def _groups_hit(
    world: World, seg: list[Array], sph: list[Array], grp: list[Array], a: tuple[int, int], b: tuple[int, int]
) -> bool:
    """Whether groups ``a`` and ``b`` (robot, group) collide as the kernels test them (capsules, then spheres)."""
    (ra, ga), (rb, gb) = a, b
    A, B = sph[ra][grp[ra] == ga], sph[rb][grp[rb] == gb]
    ca, cb = world.grp_cap[ra, ga], world.grp_cap[rb, gb]
    ea, eb = ca > 0.0 and world.grp_exact[ra, ga], cb > 0.0 and world.grp_exact[rb, gb]
    W = np.stack([seg[ra][ga], seg[rb][gb]])[None]

    def capsule_hits(c: float, k: int, S: Array) -> bool:
        P = S.reshape(1, -1, 4)
        return any(_pt_seg_d2(P, 0, i, W, 0, k) < (S[i, 3] + c) ** 2 for i in range(len(S)))

    if ca > 0.0 and cb > 0.0:
        if _seg_seg_d2(W, 0, 0, 0, 1) >= (ca + cb) ** 2:
            return False
        if ea and eb:
            return True
    if ca > 0.0 and not capsule_hits(ca, 0, B):
        return False
    if cb > 0.0 and not capsule_hits(cb, 1, A):
        return False
    if ea or eb:
        return True
    return bool((np.linalg.norm(A[:, None, :3] - B[None, :, :3], axis=2) < A[:, None, 3] + B[None, :, 3]).any())


def _firing(world: World, info: WorldInfo, model: mujoco.MjModel, qs: Array) -> list[tuple[str, Bodies, Bodies]]:
    """``(label, bodies, other bodies)`` of every part of the model that collides in state ``qs``.

    The other bodies are empty for a box (the floor, an obstacle, an object).
    """
    R = world.n_robots
    active = [info.models[r].active(bool(world.held_on[r])) for r in range(R)]
    sph = [robot_spheres(world, r, qs[r]) for r in range(R)]
    grp = [np.repeat(np.arange(world.n_grp[r]), np.diff(world.grp_start[r, : world.n_grp[r] + 1])) for r in range(R)]
    links = [info.models[r].links for r in range(R)]
    for r in range(R):  # the groups of the grasp state only (open or closing fingers)
        keep = active[r][grp[r]]
        sph[r], grp[r], links[r] = sph[r][keep], grp[r][keep], links[r][keep]
    seg = []
    for r in range(R):
        F = world_frames(world, r, qs[r])
        ends = world.grp_seg[r, : world.n_grp[r]]
        rot = F[world.grp_link[r, : world.n_grp[r]]]
        seg.append(np.einsum("gij,gej->gei", rot[:, :3, :3], ends) + rot[:, None, :3, 3])
    out: list[tuple[str, Bodies, Bodies]] = []
    for r in range(R):
        m = info.models[r]
        for b in range(world.box_c.shape[0]):
            if not world.box_on[b] or world.box_t0[b] > 0.0:
                continue
            local = (sph[r][:, :3] - world.box_c[b]) @ world.box_rot[b]
            d = local - np.clip(local, -world.box_h[b], world.box_h[b])
            hit = ((d**2).sum(axis=1) < sph[r][:, 3] ** 2) & (links[r] >= world.box_min_link[r, b])
            kind = {KIND_FLOOR: "floor", KIND_OBSTACLE: "obstacle"}.get(int(world.box_kind[b]), "object")
            for g in sorted(set(grp[r][hit].tolist())):
                out.append((f"{_group_name(model, m, g)} | {kind}", m.group_bodies[g], ()))
        for ga, gb in world.self_pairs[r, : world.n_self[r]]:
            if active[r][ga] and active[r][gb] and _groups_hit(world, seg, sph, grp, (r, int(ga)), (r, int(gb))):
                label = f"self {_group_name(model, m, ga)} | {_group_name(model, m, gb)}"
                out.append((label, m.group_bodies[ga], m.group_bodies[gb]))
    for a in range(R):
        for b in range(a + 1, R):
            hit = (
                np.linalg.norm(sph[a][:, None, :3] - sph[b][None, :, :3], axis=2)
                < sph[a][:, None, 3] + sph[b][None, :, 3]
            )
            for ga, gb in sorted({(int(grp[a][x]), int(grp[b][y])) for x, y in zip(*np.nonzero(hit), strict=True)}):
                if not _groups_hit(world, seg, sph, grp, (a, ga), (b, gb)):
                    continue
                ma, mb = info.models[a], info.models[b]
                label = f"pair {_group_name(model, ma, ga)} | {_group_name(model, mb, gb)}"
                out.append((label, ma.group_bodies[ga], mb.group_bodies[gb]))
    return out


def _row(states: int, gaps: list[float]) -> dict[str, float]:
    row: dict[str, float] = {"states": states}
    if gaps:
        row["gap_median_mm"] = round(1000 * float(np.median(gaps)), 1)
        row["gap_min_mm"] = round(1000 * float(np.min(gaps)), 1)
    return row


def breakdown(scene: SceneConfig, n: int, near_home: float, seed: int) -> dict[str, object]:
    model = build(scene, visual=False)
    world, info = build_world(scene, model)
    qs = sample_states(scene, n, np.random.default_rng(seed), near_home=near_home)
    ours = check_batch(world, qs)
    checker = MujocoChecker(scene, model)
    deepest = np.array([checker.deepest(q) for q in qs])
    alarms = np.flatnonzero(ours & (deepest >= 0.0))
    count: collections.Counter[str] = collections.Counter()
    gaps: dict[str, list[float]] = collections.defaultdict(list)
    data = checker.data
    for i in alarms:
        data.qpos[checker.qadr] = qs[i]
        mujoco.mj_kinematics(model, data)
        seen: set[str] = set()
        for label, a, b in _firing(world, info, model, qs[i]):
            if label in seen:
                continue
            seen.add(label)
            count[label] += 1
            if b:
                gaps[label].append(_gap(model, data, _geoms(model, a), _geoms(model, b)))
    free = int((deepest >= 0.0).sum())
    return {
        "states": n,
        "near_home": near_home,
        "mujoco_free": free,
        "false_alarms": len(alarms),
        "false_alarm_rate": round(len(alarms) / free, 4) if free else 0.0,
        "firing": {
            label: {
                "states": c,
                **({"gap_median_mm": round(1000 * float(np.median(gaps[label])), 1)} if gaps[label] else {}),
            }
            for label, c in count.most_common(25)
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--family", default="conveyor")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--states", type=int, default=5000)
    parser.add_argument("--tool", choices=("vacuum", "gripper"), action="append", help="default: both")
    parser.add_argument("--near-home", type=float, action="append", help="default: 0 and 0.5")
    args = parser.parse_args()
    out: dict[str, object] = {}
    for ee in args.tool or ("vacuum", "gripper"):
        scene = sample(args.family, args.seed, end_effector=ee)
        nears = args.near_home or (0.0, 0.5)
        out[ee] = {f"near_home={near}": breakdown(scene, args.states, near, 11) for near in nears}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
