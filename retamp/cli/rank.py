"""``retamp rank``: order a configuration's candidate sequences by predicted makespan (JSON on stdout)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from retamp.cli.common import DataOption, handle_errors, print_json, read_json_file, settings_for


def rank(
    scene_file: Annotated[Path, typer.Argument(metavar="SCENE.json", help="a SceneConfig JSON file")],
    candidates: Annotated[int, typer.Option(min=1, max=1000, help="sequences to draw when none are given")] = 100,
    scope: Annotated[str | None, typer.Option(help="a family or 'unified' (default: the scene's family)")] = None,
    sequences: Annotated[
        Path | None, typer.Option(help="a JSON list of sequences to rank instead of drawn candidates")
    ] = None,
    model_version: Annotated[str | None, typer.Option("--model", help="a registered model version")] = None,
    data: DataOption = None,
) -> None:
    """Rank the sequences of SCENE.json with the scope's active model."""
    from schemas.learning import RankRequest
    from services.dataset.store import open_store
    from services.learning.ranking import Ranker
    from services.learning.requests import answer

    settings = settings_for(data)
    scene = read_json_file(scene_file)
    given = read_json_file(sequences) if sequences is not None else None
    try:
        request = RankRequest.model_validate(
            {"configuration": scene, "sequences": given, "scope": scope, "candidates": candidates,
             "model_version": model_version}
        )
        with open_store(settings) as store:
            response = answer(Ranker(store), request)
    except Exception as exc:
        handle_errors(exc)
    print_json(response)
