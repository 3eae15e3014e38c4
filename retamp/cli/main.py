"""Entry point of the ``retamp`` console script."""

from __future__ import annotations

import typer

from retamp import __version__
from retamp.cli import dataset, scene
from retamp.cli.candidates import candidates
from retamp.cli.demo import demo
from retamp.cli.evaluate import evaluate
from retamp.cli.generate import generate
from retamp.cli.plan import plan
from retamp.cli.rank import rank
from retamp.cli.reconcile import reconcile
from retamp.cli.serve import serve
from retamp.cli.train import train
from retamp.cli.worker import worker

app = typer.Typer(
    name="retamp",
    help="Dataset generation for multi-robot task and motion re-planning.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
app.add_typer(scene.app, name="scene")
app.command("demo")(demo)
app.command("plan")(plan)
app.command("generate")(generate)
app.add_typer(dataset.app, name="dataset")
app.command("serve")(serve)
app.command("worker")(worker)
app.command("reconcile")(reconcile)
app.command("train")(train)
app.command("rank")(rank)
app.command("evaluate")(evaluate)
app.command("candidates")(candidates)


@app.command("version")
def version() -> None:
    """Print the retamp version."""
    typer.echo(__version__)


if __name__ == "__main__":
    app()
