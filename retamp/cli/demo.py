"""``retamp demo``: the main job on the embedded default, end to end, with progress."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.progress import Progress

from retamp.cli.common import DataOption, handle_errors, print_json, settings_for
from schemas import FAMILIES


def demo(
    seed: Annotated[int, typer.Option(min=0, help="seed of the first scene")] = 0,
    data: DataOption = None,
) -> None:
    """Sample, check and render one scene of each family into DATA/demo, then print a summary."""
    from services.scenes.feasibility import check
    from services.scenes.render import render
    from services.scenes.sampling import sample

    settings = settings_for(data)
    out = settings.data / "demo"
    out.mkdir(parents=True, exist_ok=True)
    summary: list[dict[str, object]] = []
    with Progress(transient=True) as progress:
        bar = progress.add_task("scenes", total=len(FAMILIES) * 3)
        for family in FAMILIES:
            try:
                progress.update(bar, description=f"{family}: sampling")
                scene = sample(family, seed)
                progress.advance(bar)
                progress.update(bar, description=f"{family}: checking")
                report = check(scene)
                progress.advance(bar)
                progress.update(bar, description=f"{family}: rendering")
                scene_file = out / f"{family}.json"
                scene_file.write_text(scene.model_dump_json(indent=2))
                image = out / f"{family}.png"
                render(scene, image)
                progress.advance(bar)
            except Exception as exc:
                handle_errors(exc)
            summary.append(
                {
                    "family": family,
                    "seed": scene.seed,
                    "robots": len(scene.robots),
                    "objects": len(scene.objects),
                    "feasible": report.ok,
                    "scene": str(scene_file),
                    "image": str(image),
                }
            )
    print_json({"demo": summary})
    if not all(s["feasible"] for s in summary):
        raise typer.Exit(1)
