"""Every registered family: samples build, hold still for 1 s of simulation, and pass the check."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from retamp.errors import UnknownNameError
from schemas import SceneConfig
from services.scenes.builder import arm_actuators, build, initial_data, object_geom
from services.scenes.families.base import FamilyConfig, SceneFamily
from services.scenes.feasibility import MAX_GRASP_WIDTH, check
from services.scenes.registry import FAMILIES, family_names, get_family
from services.scenes.sampling import sample

SEEDS = range(25)
SIM_SECONDS = 1.0
SETTLE_TOL = 3e-3
"""A box resting on its support moves less than this (m) in a second of simulation."""


@pytest.mark.parametrize("family", family_names())
@pytest.mark.parametrize("seed", SEEDS)
def test_family_sample_simulates_cleanly_and_is_feasible(family: str, seed: int) -> None:
    scene = sample(family, seed)
    model = build(scene, visual=False)
    data = initial_data(model, scene)
    for robot in scene.robots:
        for name, q in zip(arm_actuators(robot.id), robot.start_q, strict=True):
            data.ctrl[model.actuator(name).id] = q
    start = {o.id: data.body(object_geom(o.id)).xpos.copy() for o in scene.objects}
    for _ in range(round(SIM_SECONDS / model.opt.timestep)):
        mujoco.mj_step(model, data)
    warnings = {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(data.warning) if w.number}
    assert not warnings, warnings
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    for o in scene.objects:
        moved = float(np.linalg.norm(data.body(object_geom(o.id)).xpos - start[o.id]))
        assert moved < SETTLE_TOL, f"{o.id} moved {moved:.4f} m: it was not resting"
    report = check(scene, model)
    assert report.ok, report.reasons
    _assert_family_layout(scene)


def _assert_family_layout(scene: SceneConfig) -> None:
    family = get_family(scene.family)
    n_r, n_o = len(scene.robots), len(scene.objects)
    assert family.robot_limits[0] <= n_r <= family.robot_limits[1]
    assert family.object_limits[0] <= n_o <= family.object_limits[1]
    config = family.default_config()
    for o in scene.objects:
        assert all(config.box_size[0] <= s <= config.box_size[1] for s in o.size)
        for p in (o.start, o.goal):
            assert scene.workspace.contains(p.pos)
            assert p.quat[1] == p.quat[2] == 0.0  # upright, yaw only
        if scene.robots[0].end_effector == "gripper":
            assert min(o.size[:2]) <= MAX_GRASP_WIDTH
    supports = {ob.name: ob for ob in scene.obstacles}

    def support_of(z_bottom: float) -> str:
        if abs(z_bottom) < 1e-9:
            return "floor"
        tops = [
            n for n, ob in supports.items() if ob.support and abs(ob.pose.pos[2] + ob.size[2] / 2 - z_bottom) < 1e-9
        ]
        assert tops, f"no support top at z {z_bottom}"
        return tops[0]

    starts = [support_of(o.start.pos[2] - o.size[2] / 2) for o in scene.objects]
    goals = [support_of(o.goal.pos[2] - o.size[2] / 2) for o in scene.objects]
    if scene.family == "random":
        assert set(starts) == set(goals) == {"floor"}
        bases = [np.array(r.base.pos[:2]) for r in scene.robots]
        assert all(np.linalg.norm(a - b) >= 0.5 for i, a in enumerate(bases) for b in bases[i + 1 :])
    elif scene.family == "husky":
        assert set(starts) == set(goals) == {"table"}
        assert {r.mount for r in scene.robots} == {"husky_chassis"}
        assert all(math.isclose(r.base.pos[2], 0.37) for r in scene.robots)
    elif scene.family == "conveyor":
        assert set(starts) == {"conveyor"} and set(goals) == {"floor"}
        assert all(abs(o.goal.pos[1]) >= 0.85 for o in scene.objects)
    elif scene.family == "shelf":
        assert all(s.startswith("shelf_board") for s in starts) and set(goals) == {"goal_table"}


def test_registry_holds_the_four_families_in_schema_order() -> None:
    from schemas import FAMILIES as SCHEMA_FAMILIES

    assert family_names() == SCHEMA_FAMILIES


@pytest.mark.parametrize("family", family_names())
def test_family_has_a_frozen_default_config(family: str) -> None:
    fam = FAMILIES[family]
    assert isinstance(fam, SceneFamily) and fam.name == family
    config = fam.default_config()
    assert isinstance(config, FamilyConfig)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.robots = (1, 1)  # type: ignore[misc]
    assert fam.robot_limits[0] <= config.robots[0] <= config.robots[1] <= fam.robot_limits[1]


def test_shelf_uses_the_gripper_and_others_the_vacuum() -> None:
    assert get_family("shelf").default_config().end_effector == "gripper"
    assert {get_family(f).default_config().end_effector for f in ("random", "husky", "conveyor")} == {"vacuum"}


def test_unknown_family_lists_the_known_names() -> None:
    with pytest.raises(UnknownNameError) as err:
        get_family("warehouse")
    message = str(err.value)
    assert "warehouse" in message
    for name in ("random", "husky", "conveyor", "shelf"):
        assert name in message
