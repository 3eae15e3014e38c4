"""``retamp train``, ``retamp rank``, ``retamp evaluate`` and the demo's model step, from the outside."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from fastapi.testclient import TestClient
from typer.testing import CliRunner

from api.app import create_app
from retamp.cli.demo import Demo, train_and_rank
from retamp.cli.main import app
from retamp.settings import Settings
from services.dataset.store import DatasetStore
from services.learning.baseline import BASELINE, JOINT_BASELINE, WAITING_BASELINE
from tests.services.learning import factory
from workers.app import create_celery
from workers.dispatch import CeleryDispatcher

runner = CliRunner()
TINY = ["--epochs", "3", "--batch-size", "16"]


def _flat(text: str) -> str:
    """The console wraps long lines; compare with single spaces."""
    return " ".join(text.split())


def _filled(tmp_path: Path, configs: int = 4) -> Path:
    data = tmp_path / "data"
    with DatasetStore(Settings(data=data)) as store:
        factory.fill(store, configs=configs)
    return data


def test_train_then_rank_from_the_command_line(tmp_path: Path) -> None:
    data = _filled(tmp_path)
    res = runner.invoke(app, ["train", "--scope", "conveyor", *TINY, "--data", str(data)])
    assert res.exit_code == 0, res.output
    trained = json.loads(res.stdout)
    assert trained["active"] and trained["data"]["plans"] == 4 * 32
    assert (data / trained["weights_file"]).is_file()
    assert {Path(f).name for f in trained["files"]} == {"metrics.csv", "metrics.json", "loss_curves.png"}
    with DatasetStore(Settings(data=data)) as store:
        scene = store.list_plans(limit=1)[0].configuration_id
        scene_json = store.get_configuration(scene).scene
    (tmp_path / "scene.json").write_text(scene_json)
    seqs = [s.model_dump(mode="json") for s in factory.sequences(("r0", "r1"), ("b0", "b1"))]
    (tmp_path / "seqs.json").write_text(json.dumps(seqs))
    res = runner.invoke(app, ["rank", str(tmp_path / "scene.json"), "--sequences", str(tmp_path / "seqs.json"),
                              "--data", str(data)])
    assert res.exit_code == 0, res.output
    ranked = json.loads(res.stdout)
    assert ranked["model_version"] == trained["version"] and len(ranked["ranked"]) == 32
    res = runner.invoke(app, ["rank", str(tmp_path / "scene.json"), "--scope", "unified", "--data", str(data)])
    assert res.exit_code == 1 and "no active model for scope 'unified'" in _flat(res.output)
    res = runner.invoke(app, ["train", "--scope", "kitchen", "--data", str(data)])
    assert res.exit_code == 1 and "known: conveyor, husky, random, shelf, unified" in _flat(res.output)
    assert "Traceback" not in res.output


def test_evaluate_writes_figures_summary_and_report(tmp_path: Path) -> None:
    data = _filled(tmp_path)
    assert runner.invoke(app, ["train", "--scope", "conveyor", *TINY, "--data", str(data)]).exit_code == 0
    out = tmp_path / "eval"
    res = runner.invoke(app, ["evaluate", "--family", "conveyor", "--configs", "1", "--candidates", "3",
                              "--repeats", "1", "--sequence-budget-s", "2", "--min-valid", "0", "--out", str(out),
                              "--data", str(data)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    (version,) = summary["models"]
    assert summary["configurations"][0]["attempts"] == summary["configurations"][0]["candidates"] <= 3
    assert set(summary["models"][version]["medians"]) >= {"spearman", "kendall", "top1_regret",
                                                          "time_to_best_s_predicted", "time_to_best_s_random"}
    assert summary["training"][version]["plans"] == 4 * 32
    assert set(summary["baseline"]["medians"]) == set(summary["models"][version]["medians"])
    assert "baseline: `span` proxy" in (out / "report.md").read_text()
    assert "baseline: `jspan` joint replay" in (out / "report.md").read_text()
    assert set(summary["joint_baseline"]["medians"]) == set(summary["models"][version]["medians"])
    assert set(summary["waiting_baseline"]["medians"]) == set(summary["models"][version]["medians"])
    assert "baseline: `wspan` waiting replay" in (out / "report.md").read_text()
    assert set(summary["oracle"]["medians"]) == set(summary["models"][version]["medians"])
    assert "oracle: median planned makespan of the other repeats" in (out / "report.md").read_text()
    assert "Training data" in (out / "report.md").read_text()
    assert list(out.glob("makespan_config0_*.png")) and (out / "ranking.png").stat().st_size > 0
    (run,) = json.loads((out / "outcomes.json").read_text())["configurations"]
    assert run["configuration_id"] == summary["configurations"][0]["configuration_id"]
    assert len(run["attempts"]) == 1 and len(run["attempts"][0]) == len(run["candidates"])
    assert set(run["predictions"]) == {version, BASELINE, JOINT_BASELINE, WAITING_BASELINE}
    assert len(run["predictions"][version]) == len(run["predictions"][JOINT_BASELINE]) == len(run["candidates"])
    assert sorted(run["random_orders"][0]) == list(range(len(run["candidates"])))
    again = tmp_path / "again"
    res = runner.invoke(app, ["evaluate", "--family", "conveyor", "--replay", str(out), "--out", str(again),
                              "--model", version, "--data", str(data)])
    assert res.exit_code == 0, res.output
    replayed = json.loads((again / "summary.json").read_text())
    assert replayed["models"][version]["per_configuration"] == summary["models"][version]["per_configuration"]
    assert replayed["params"] == summary["params"] and replayed["baseline"] == summary["baseline"]
    assert replayed["wall_s"] == summary["wall_s"] and summary["replay_s"] is None and replayed["replay_s"] > 0
    assert "ranked again by the models here" in (again / "report.md").read_text()
    res = runner.invoke(app, ["evaluate", "--family", "husky", "--replay", str(out), "--out", str(again),
                              "--data", str(data)])
    assert res.exit_code == 1 and "holds a 'conveyor' evaluation, not 'husky'" in _flat(res.output)
    res = runner.invoke(app, ["evaluate", "--family", "conveyor", "--replay", str(tmp_path), "--out", str(again),
                              "--data", str(data)])
    assert res.exit_code == 1 and "give the --out folder of an earlier retamp evaluate" in _flat(res.output)
    doc = json.loads((out / "outcomes.json").read_text())
    del doc["configurations"][0]["attempts"]
    (again / "outcomes.json").write_text(json.dumps(doc))
    res = runner.invoke(app, ["evaluate", "--family", "conveyor", "--replay", str(again), "--out", str(tmp_path / "x"),
                              "--model", version, "--data", str(data)])
    assert res.exit_code == 1 and "configuration 0 of the outcomes file" in _flat(res.output)
    assert "missing key 'attempts'" in _flat(res.output) and "Traceback" not in res.output
    doc = json.loads((out / "outcomes.json").read_text())
    doc["configurations"][0]["random_orders"][0].append(99)
    (again / "outcomes.json").write_text(json.dumps(doc))
    res = runner.invoke(app, ["evaluate", "--family", "conveyor", "--replay", str(again), "--out", str(tmp_path / "x"),
                              "--model", version, "--data", str(data)])
    assert res.exit_code == 1 and "does not match them one to one" in _flat(res.output)


def test_evaluate_plans_with_baselines_alone_and_a_model_ranks_the_attempts_later(tmp_path: Path) -> None:
    data = _filled(tmp_path)
    out = tmp_path / "eval"
    common = ["evaluate", "--family", "conveyor", "--configs", "1", "--candidates", "3", "--repeats", "1",
              "--sequence-budget-s", "2", "--min-valid", "0", "--data", str(data)]
    res = runner.invoke(app, [*common, "--out", str(out)])
    assert res.exit_code == 1 and "no model to evaluate" in _flat(res.output)
    res = runner.invoke(app, [*common, "--out", str(out), "--baselines-only"])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["models"] == {} and set(summary["baseline"]["medians"]) >= {"spearman", "kendall"}
    assert not (out / "outcomes.partial.json").exists()
    partial = tmp_path / "partial"
    partial.mkdir()
    (partial / "outcomes.partial.json").write_text(json.dumps(
        {"params": {**summary["params"], "repeats": 4}, "wall_s": 1.0, "outcomes": []}
    ))
    res = runner.invoke(app, [*common, "--out", str(partial), "--baselines-only"])
    assert res.exit_code == 1 and "holds a partial evaluation planned with repeats=4;" in _flat(res.output)
    (run,) = json.loads((out / "outcomes.json").read_text())["configurations"]
    assert set(run["predictions"]) == {BASELINE, JOINT_BASELINE, WAITING_BASELINE}
    res = runner.invoke(app, [*common, "--out", str(tmp_path / "b"), "--baselines-only", "--replay", str(out)])
    assert res.exit_code == 0, res.output
    baselines_again = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert baselines_again["models"] == {} and baselines_again["baseline"] == summary["baseline"]
    assert baselines_again["oracle"] == summary["oracle"]
    assert "ranked again by the baselines alone here" in _flat((tmp_path / "b" / "report.md").read_text())
    res = runner.invoke(app, [*common, "--out", str(tmp_path / "x"), "--baselines-only", "--model", "v1"])
    assert res.exit_code == 1 and "give it no --model" in _flat(res.output) and not (tmp_path / "x").exists()
    assert runner.invoke(app, ["train", "--scope", "conveyor", *TINY, "--data", str(data)]).exit_code == 0
    res = runner.invoke(app, ["evaluate", "--family", "conveyor", "--replay", str(out), "--out", str(tmp_path / "r"),
                              "--data", str(data)])
    assert res.exit_code == 0, res.output
    replayed = json.loads((tmp_path / "r" / "summary.json").read_text())
    (version,) = replayed["models"]
    assert replayed["baseline"] == summary["baseline"]
    assert replayed["models"][version]["per_configuration"][0]["configuration_id"] == run["configuration_id"]


def test_evaluations_planned_alike_are_reported_as_one_set(tmp_path: Path) -> None:
    data = _filled(tmp_path)
    common = ["evaluate", "--family", "conveyor", "--configs", "1", "--candidates", "3", "--repeats", "1",
              "--sequence-budget-s", "2", "--min-valid", "0", "--baselines-only", "--data", str(data)]
    first, second = tmp_path / "s0", tmp_path / "s1"
    assert runner.invoke(app, [*common, "--out", str(first), "--seed", "0"]).exit_code == 0
    assert runner.invoke(app, [*common, "--out", str(second), "--seed", "1"]).exit_code == 0
    assert runner.invoke(app, ["train", "--scope", "conveyor", *TINY, "--data", str(data)]).exit_code == 0
    merged = tmp_path / "both"
    replay = ["evaluate", "--family", "conveyor", "--replay", str(first), "--replay", str(second), "--data", str(data)]
    res = runner.invoke(app, [*replay, "--out", str(merged)])
    assert res.exit_code == 0, res.output
    summary = json.loads((merged / "summary.json").read_text())
    parts = [json.loads((f / "summary.json").read_text()) for f in (first, second)]
    assert [c["configuration_id"] for c in summary["configurations"]] == [
        p["configurations"][0]["configuration_id"] for p in parts
    ]
    assert summary["params"]["configs"] == 2 and [s["seed"] for s in summary["sources"]] == [0, 1]
    planned_wall_s = [json.loads((f / "outcomes.json").read_text())["wall_s"] for f in (first, second)]
    assert summary["wall_s"] == round(sum(planned_wall_s), 1)  # the sum of the unrounded wall times
    assert summary["baseline"]["per_configuration"] == [p["baseline"]["per_configuration"][0] for p in parts]
    assert "from 2 evaluations planned alike" in _flat((merged / "report.md").read_text())
    again = tmp_path / "again"
    res = runner.invoke(app, ["evaluate", "--family", "conveyor", "--replay", str(merged), "--out", str(again),
                              "--data", str(data)])
    assert res.exit_code == 0, res.output
    assert json.loads((again / "summary.json").read_text())["sources"] == summary["sources"]
    res = runner.invoke(app, [*replay, "--replay", str(first), "--out", str(tmp_path / "x")])
    assert res.exit_code == 1 and "would count twice in the medians" in _flat(res.output)
    doc = json.loads((second / "outcomes.json").read_text())
    doc["params"]["repeats"] = 2
    (second / "outcomes.json").write_text(json.dumps(doc))
    res = runner.invoke(app, [*replay, "--out", str(tmp_path / "x")])
    assert res.exit_code == 1 and "planned with repeats=2" in _flat(res.output)
    assert "only evaluations planned alike" in _flat(res.output) and not (tmp_path / "x").exists()


def test_evaluate_replaces_configurations_with_too_few_valid_plans_and_says_when_none_are_left(
    tmp_path: Path,
) -> None:
    data = _filled(tmp_path)
    assert runner.invoke(app, ["train", "--scope", "conveyor", *TINY, "--data", str(data)]).exit_code == 0
    common = ["evaluate", "--family", "conveyor", "--configs", "1", "--repeats", "1", "--out", str(tmp_path / "e"),
              "--data", str(data)]
    res = runner.invoke(app, [*common, "--candidates", "3", "--min-valid", "4"])
    assert res.exit_code == 1 and "min_valid is 4; it cannot exceed candidates (3)" in _flat(res.output)
    res = runner.invoke(app, [*common, "--candidates", "2", "--min-valid", "1", "--sequence-budget-s", "0.001"])
    assert res.exit_code == 1, res.output
    assert "found 0 of 1 held-out 'conveyor' configurations with at least 1 validly planned" in _flat(res.output)
    assert "lower --min-valid" in _flat(res.output) and "Traceback" not in res.output
    assert not (tmp_path / "e" / "summary.json").exists()


def test_the_demo_step_ends_with_a_trained_model_and_one_rank_answer(tmp_path: Path) -> None:
    data = _filled(tmp_path, configs=3)
    settings = Settings(data=data, api_token="t")
    celery = create_celery(settings, eager=True)
    try:
        with TestClient(create_app(settings, CeleryDispatcher(celery)), headers={"Authorization": "Bearer t"}) as c:
            scene = c.post("/scenes", json={"family": "conveyor", "seed": 0}).json()
            demo = Demo(url="http://testserver", token="t", data=data, seed=0)
            demo.http.close()
            demo.http = c
            demo.summary["scene"] = {"id": scene["id"]}
            train_and_rank(demo)
    finally:
        celery.close_store()
    assert demo.summary["model"]["plans"] == 3 * 32
    assert demo.summary["rank"]["model_version"] == demo.summary["model"]["version"]
    assert demo.summary["rank"]["candidates"] >= 1 and "training_job" not in demo.summary


def test_candidates_plans_and_stores_every_drawn_sequence_then_resumes(tmp_path: Path) -> None:
    data = tmp_path / "data"
    args = ["candidates", "--family", "conveyor", "--configs", "1", "--candidates", "2", "--sequence-budget-s", "5",
            "--data", str(data)]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    (summary,) = json.loads(first.stdout[first.stdout.index("{"):])["families"]
    assert summary["family"] == "conveyor"
    assert summary["attempts"] == 2 and summary["configurations"] == 1
    with DatasetStore(Settings(data=data)).open() as store:
        assert store.count_plans() == 2
    again = runner.invoke(app, args)
    assert again.exit_code == 0, again.output
    (resumed,) = json.loads(again.stdout[again.stdout.index("{"):])["families"]
    assert resumed["attempts"] == 0 and resumed["skipped"] == 1


def test_candidates_refuses_an_unknown_family_and_names_the_known_ones(tmp_path: Path) -> None:
    result = runner.invoke(app, ["candidates", "--family", "kitchen", "--configs", "1", "--data", str(tmp_path)])
    assert result.exit_code != 0
    assert "kitchen" in _flat(result.output) and "conveyor" in _flat(result.output)


def test_sigterm_stops_evaluate_and_its_planning_processes(tmp_path: Path) -> None:
    data = _filled(tmp_path)
    assert runner.invoke(app, ["train", "--scope", "conveyor", *TINY, "--data", str(data)]).exit_code == 0
    log = tmp_path / "evaluate.log"
    with log.open("wb") as sink:
        proc = subprocess.Popen(
            [sys.executable, "-m", "retamp.cli.main", "evaluate", "--family", "conveyor", "--configs", "4",
             "--candidates", "100", "--repeats", "5", "--workers", "2", "--min-valid", "0",
             "--out", str(tmp_path / "e"), "--data", str(data)],
            stdout=subprocess.DEVNULL, stderr=sink,
        )
    children: list[int] = []
    try:
        deadline = time.monotonic() + 180
        while not re.search(r"evaluate [1-9]\d*/", log.read_text()):  # the workers are planning
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.5)
        children = _children(proc.pid)
        assert len(children) >= 2
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        deadline = time.monotonic() + 20
        while any(Path(f"/proc/{c}").exists() for c in children) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [c for c in children if Path(f"/proc/{c}").exists()], "planning processes outlived evaluate"
    finally:
        if proc.poll() is None:
            proc.kill()
        for c in children:
            if Path(f"/proc/{c}").exists():
                os.kill(c, signal.SIGKILL)


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True, check=False)
    return [int(p) for p in out.stdout.split()]
