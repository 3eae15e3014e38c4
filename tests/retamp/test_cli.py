"""The console script from the outside: JSON on stdout, exit codes, clear errors without tracebacks."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from retamp.cli.main import app
from schemas import SceneConfig

runner = CliRunner()


def test_scene_sample_is_deterministic_json() -> None:
    a = runner.invoke(app, ["scene", "sample", "--family", "husky", "--seed", "4"])
    b = runner.invoke(app, ["scene", "sample", "--family", "husky", "--seed", "4"])
    assert a.exit_code == 0, a.output
    assert a.stdout == b.stdout
    scene = SceneConfig.model_validate_json(a.stdout)
    assert scene.family == "husky" and scene.seed == 4


def test_scene_sample_refuses_an_unknown_family_and_a_count_out_of_range() -> None:
    res = runner.invoke(app, ["scene", "sample", "--family", "kitchen", "--seed", "1"])
    assert res.exit_code == 1 and "conveyor, husky, random, shelf" in res.output
    res = runner.invoke(app, ["scene", "sample", "--family", "husky", "--seed", "1", "--robots", "5"])
    assert res.exit_code == 1 and "exactly 2 robots" in res.output
    assert "Traceback" not in res.output


def test_scene_check_exit_codes(tmp_path: Path) -> None:
    res = runner.invoke(app, ["scene", "sample", "--family", "random", "--seed", "2"])
    good = tmp_path / "good.json"
    good.write_text(res.stdout)
    res = runner.invoke(app, ["scene", "check", str(good)])
    assert res.exit_code == 0 and "feasible" in res.stdout and "checked:" in res.stdout
    raw = json.loads(good.read_text())
    raw["objects"][0]["start"]["pos"][2] += 0.3  # floating in the air
    floating = tmp_path / "floating.json"
    floating.write_text(json.dumps(raw))
    res = runner.invoke(app, ["scene", "check", str(floating), "--json"])
    assert res.exit_code == 1
    report = json.loads(res.stdout)
    assert not report["ok"] and any(raw["objects"][0]["id"] in r for r in report["reasons"])
    raw["objects"][0]["size"] = [-1, 0, 0]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    res = runner.invoke(app, ["scene", "check", str(bad)])
    assert res.exit_code == 1 and "objects.0.size" in res.output and "[0.01, 0.5]" in res.output
    res = runner.invoke(app, ["scene", "check", str(tmp_path / "missing.json")])
    assert res.exit_code == 1 and "cannot read" in res.output


def test_scene_import_of_tapas_files(tmp_path: Path) -> None:
    robots = {
        "a0": {"base_pos": [0, 0, 0], "base_quat": [2, 0, 0, 0], "parent": "table", "type": "ur5_vacuum"},
        "a1": {"base_pos": [1.2, 0, 0], "base_quat": [0, 0, 0, 1], "parent": "table", "type": "ur5_gripper",
               "vmax": 0.04},
    }
    objects = [
        {"shape": [0.06, 0.06, 0.06], "start_pos": [0.5, 0.1, 0.03], "start_quat": [1, 0, 0, 0],
         "goal_pos": [0.6, -0.3, 0.03], "goal_quat": [1, 0, 0, 0]},
    ]
    (tmp_path / "r.json").write_text(json.dumps(robots))
    (tmp_path / "o.json").write_text(json.dumps(objects))
    res = runner.invoke(app, ["scene", "import", "--robots", str(tmp_path / "r.json"),
                              "--objects", str(tmp_path / "o.json")])
    assert res.exit_code == 0, res.output
    scene = SceneConfig.model_validate_json(res.stdout)
    assert [r.id for r in scene.robots] == ["a0", "a1"]
    assert scene.robots[0].base.quat == (1.0, 0.0, 0.0, 0.0)
    assert scene.robots[1].end_effector == "gripper" and scene.robots[1].vmax == (0.04,) * 6
    assert scene.objects[0].id == "obj0" and scene.obstacles == []
    robots["a0"]["type"] = "ur10_vacuum"
    (tmp_path / "r.json").write_text(json.dumps(robots))
    res = runner.invoke(app, ["scene", "import", "--robots", str(tmp_path / "r.json"),
                              "--objects", str(tmp_path / "o.json")])
    assert res.exit_code == 1 and "ur5_vacuum" in res.output
