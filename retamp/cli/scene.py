"""``retamp scene``: sample, import, check and render scene configurations."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError

from retamp.cli.common import DataOption, fail, handle_errors, print_json, read_json_file, settings_for
from schemas import FAMILIES, SceneConfig

app = typer.Typer(help="Sample, import, check and render scene configurations.", no_args_is_help=True)


def load_scene(path: Path) -> SceneConfig:
    """Read and validate a SceneConfig JSON file; exit 1 with the field errors when it is invalid."""
    raw = read_json_file(path)
    try:
        return SceneConfig.model_validate(raw)
    except ValidationError as exc:
        handle_errors(exc)


@app.command("sample")
def sample_cmd(
    family: Annotated[str, typer.Option(help=f"scene family: {', '.join(FAMILIES)}")],
    seed: Annotated[int, typer.Option(min=0, help="integer seed; the same seed gives the same scene")],
    robots: Annotated[int | None, typer.Option(help="number of robots (default: the family's range)")] = None,
    objects: Annotated[int | None, typer.Option(help="number of objects (default: the family's range)")] = None,
    data: DataOption = None,
) -> None:
    """Sample a feasible scene of a family and print its SceneConfig JSON."""
    from services.scenes.sampling import sample

    settings = settings_for(data)
    overrides = {k: v for k, v in {"robots": robots, "objects": objects}.items() if v is not None}
    try:
        scene = sample(family, seed, tries=settings.feasibility_tries, **overrides)
    except Exception as exc:
        handle_errors(exc)
    print_json(scene)


@app.command("import")
def import_cmd(
    robots: Annotated[Path, typer.Option("--robots", help="TAPAS / 24-data-gen robot file (JSON)")],
    objects: Annotated[Path, typer.Option("--objects", help="TAPAS / 24-data-gen object file (JSON)")],
    family: Annotated[str, typer.Option(help=f"scene family: {', '.join(FAMILIES)}")] = "random",
    data: DataOption = None,
) -> None:
    """Read TAPAS / 24-data-gen input files and print the equivalent SceneConfig JSON."""
    from services.scenes.tapas import import_tapas

    settings_for(data)
    try:
        scene = import_tapas(read_json_file(robots), read_json_file(objects), family=family)
    except Exception as exc:
        handle_errors(exc)
    print_json(scene)


@app.command("check")
def check_cmd(
    file: Annotated[Path, typer.Argument(help="SceneConfig JSON file")],
    json_out: Annotated[bool, typer.Option("--json", help="print the report as JSON")] = False,
    data: DataOption = None,
) -> None:
    """Check that a scene is feasible: exit 0 when it is, 1 with the reasons when it is not."""
    from services.scenes.feasibility import check

    settings_for(data)
    scene = load_scene(file)
    try:
        report = check(scene)
    except Exception as exc:
        handle_errors(exc)
    if json_out:
        print_json({"ok": report.ok, "checks": list(report.checks), "reasons": list(report.reasons)})
    else:
        for line in report.checks:
            typer.echo(f"checked: {line}")
        for line in report.reasons:
            typer.echo(f"problem: {line}")
        typer.echo("feasible" if report.ok else f"infeasible: {len(report.reasons)} problem(s)")
    if not report.ok:
        raise typer.Exit(1)


@app.command("render")
def render_cmd(
    file: Annotated[Path, typer.Argument(help="SceneConfig JSON file")],
    out: Annotated[Path, typer.Option("--out", help="PNG file to write")],
    width: Annotated[int, typer.Option(min=64, max=4096)] = 960,
    height: Annotated[int, typer.Option(min=64, max=4096)] = 720,
    data: DataOption = None,
) -> None:
    """Render a scene offscreen to a PNG file."""
    from services.scenes.render import render

    settings_for(data)
    scene = load_scene(file)
    if out.suffix.lower() != ".png":
        fail(f"--out must name a .png file, got {out.name!r}")
    try:
        render(scene, out, width=width, height=height)
    except Exception as exc:
        handle_errors(exc)
    typer.echo(str(out))
