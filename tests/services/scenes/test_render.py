"""Offscreen rendering to PNG."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from schemas import Bounds, ObjectConfig, Obstacle, Pose, RobotConfig, SceneConfig
from services.scenes import render as render_module


def _scene() -> SceneConfig:
    yaw = (math.cos(math.pi / 2), 0.0, 0.0, math.sin(math.pi / 2))
    return SceneConfig(
        family="random",
        robots=[
            RobotConfig(id="r0", base=Pose(pos=(-0.5, 0.0, 0.7)), mount="table"),
            RobotConfig(id="r1", end_effector="gripper", base=Pose(pos=(0.5, 0.0, 0.7), quat=yaw), mount="table"),
        ],
        objects=[
            ObjectConfig(
                id="b0", size=(0.08, 0.08, 0.08), start=Pose(pos=(0.0, 0.2, 0.74)), goal=Pose(pos=(0.0, -0.2, 0.74))
            )
        ],
        obstacles=[Obstacle(name="table", kind="table", size=(1.6, 0.8, 0.7), pose=Pose(pos=(0.0, 0.0, 0.35)))],
        workspace=Bounds(lo=(-1.0, -1.0, 0.0), hi=(1.0, 1.0, 1.8)),
    )


@pytest.fixture(scope="module")
def backend() -> str:
    if render_module.BACKEND is None:
        pytest.skip("no headless OpenGL backend: install libegl1 libegl-mesa0 libgl1-mesa-dri (or libosmesa6)")
    return render_module.BACKEND


def test_render_writes_a_non_blank_png(backend: str, tmp_path: Path) -> None:
    out = render_module.render(_scene(), tmp_path / "sub" / "scene.png", width=320, height=240)
    assert out == tmp_path / "sub" / "scene.png"
    assert [p.name for p in out.parent.iterdir()] == ["scene.png"]  # no temporary file left
    with Image.open(out) as image:
        assert image.format == "PNG" and image.size == (320, 240)
        pixels = np.asarray(image.convert("RGB"), dtype=float)
    assert pixels.std() > 10.0
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 100


def test_render_larger_than_default_framebuffer(backend: str) -> None:
    image = render_module.render_array(_scene(), width=1600, height=1200)
    assert image.shape == (1200, 1600, 3) and image.dtype == np.uint8
