"""``retamp plan``: plan one scene, one given sequence or an anytime search over sequences."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from pydantic import ValidationError
from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

from retamp.cli.common import DataOption, err_console, handle_errors, print_json, read_json_file, settings_for
from retamp.cli.progress import LoggedProgress
from retamp.cli.scene import load_scene
from schemas import Sequence


def plan(
    scene_file: Annotated[Path, typer.Argument(help="SceneConfig JSON file")],
    sequence_file: Annotated[
        Path | None, typer.Option("--sequence", help="plan only this Sequence (JSON: {\"tasks\": [...]})")
    ] = None,
    search: Annotated[str, typer.Option("--search", help="sequence search: random | greedy")] = "greedy",
    budget_s: Annotated[float, typer.Option("--budget-s", min=0.0, help="compute budget of the search (s)")] = 10.0,
    max_plans: Annotated[int, typer.Option("--max-plans", min=1, help="stop after this many successful plans")] = 10,
    seed: Annotated[int, typer.Option(min=0, help="seed of the search")] = 0,
    planner: Annotated[str, typer.Option(help="motion planner: strrt | ompl-rrtconnect")] = "strrt",
    out: Annotated[Path | None, typer.Option("--out", help="write plans and trajectories into this folder")] = None,
    data: DataOption = None,
) -> None:
    """Plan a scene and print a JSON summary of every attempt (valid plans with their makespans)."""
    from services.planning.plan_scene import plan_scene

    settings_for(data)
    scene = load_scene(scene_file)
    sequence = None
    if sequence_file is not None:
        try:
            sequence = Sequence.model_validate(read_json_file(sequence_file))
        except ValidationError as exc:
            handle_errors(exc)
    if search not in ("random", "greedy"):
        handle_errors(ValueError(f"unknown search {search!r}; known: greedy, random"))
    plans: list[dict[str, Any]] = []
    try:
        with LoggedProgress(
            TextColumn("[bold]planning"), BarColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
            label="planning", console=err_console, transient=True,
        ) as progress:
            bar = progress.add_task("", total=max_plans)
            for attempt in plan_scene(scene, sequence, search, budget_s, max_plans, seed, planner):
                s = attempt.summary
                row = {
                    "sequence": json.loads(s.sequence.model_dump_json())["tasks"],
                    "status": s.status,
                    "valid": s.valid,
                    "makespan": s.makespan,
                    "compute_s": round(s.compute_s, 4),
                    "cumulative_s": round(s.cumulative_s, 4),
                    "lower_bound": s.lower_bound,
                    "failure_reason": s.failure_reason,
                }
                if out is not None and attempt.planned is not None:
                    row["files"] = _write(out, len(plans), attempt.planned)
                plans.append(row)
                best = min((p["makespan"] for p in plans if p["valid"]), default=None)
                progress.update(bar, completed=sum(p["valid"] for p in plans),
                                description=f"{len(plans)} tried, best makespan {best}")
    except Exception as exc:
        handle_errors(exc)
    valid = [p for p in plans if p["valid"]]
    print_json(
        {
            "scene": scene.content_hash(),
            "planner": planner,
            "search": search if sequence is None else "given",
            "attempts": len(plans),
            "valid_plans": len(valid),
            "best_makespan": min((p["makespan"] for p in valid), default=None),
            "plans": plans,
        }
    )
    if not valid:
        raise typer.Exit(1)


def _write(out: Path, i: int, planned: Any) -> dict[str, str]:
    out.mkdir(parents=True, exist_ok=True)
    plan_path = out / f"plan_{i:03d}.json"
    traj_path = out / f"trajectory_{i:03d}.npz"
    tmp = plan_path.with_suffix(".json.tmp")
    tmp.write_text(planned.plan.model_dump_json(indent=2))
    tmp.replace(plan_path)
    t = planned.trajectory
    tmp_npz = out / f".trajectory_{i:03d}.tmp.npz"
    np.savez_compressed(tmp_npz, q=t.q, ee=t.ee, objects=t.objects, held=t.held,
                        robot_ids=np.array(t.robot_ids), object_ids=np.array(t.object_ids))
    tmp_npz.replace(traj_path)
    return {"plan": str(plan_path), "trajectory": str(traj_path)}
