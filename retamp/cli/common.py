"""Shared pieces of the CLI: the data option, JSON output, loading input files, error display."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer
from pydantic import BaseModel, ValidationError
from rich.console import Console

from retamp.errors import RetampError
from retamp.settings import Settings, get_settings

err_console = Console(stderr=True)

DataOption = Annotated[
    Path | None,
    typer.Option("--data", help="data root (default: RETAMP_DATA or ./data)", show_default=False),
]


def settings_for(data: Path | None) -> Settings:
    """Settings from the environment, with ``--data`` taking precedence over ``RETAMP_DATA``."""
    return get_settings(data=data) if data is not None else get_settings()


def print_json(value: BaseModel | dict[str, Any] | list[Any]) -> None:
    """Print one JSON document on stdout (machine-readable output)."""
    if isinstance(value, BaseModel):
        sys.stdout.write(value.model_dump_json(indent=2) + "\n")
    else:
        sys.stdout.write(json.dumps(value, indent=2) + "\n")
    sys.stdout.flush()


def fail(message: str, code: int = 1) -> NoReturn:
    """Print an error on stderr and exit with ``code``; never a traceback."""
    err_console.print(f"[red]error:[/red] {message}", highlight=False)
    raise typer.Exit(code)


def describe_validation_error(exc: ValidationError) -> str:
    """One line per problem: the field path, what is wrong, and what is allowed."""
    lines = []
    for e in exc.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(root)"
        lines.append(f"{loc}: {e['msg']}")
    return "invalid input:\n  " + "\n  ".join(lines)


def read_json_file(path: Path) -> Any:
    """Parse a JSON file, failing with a clear message when it is missing or malformed."""
    try:
        text = path.read_text()
    except OSError as exc:
        fail(f"cannot read {path}: {exc.strerror}")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        fail(f"{path} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}")


def handle_errors(exc: BaseException) -> NoReturn:
    """Turn an expected error into a message and exit status 1."""
    if isinstance(exc, ValidationError):
        fail(describe_validation_error(exc))
    if isinstance(exc, RetampError | ValueError):
        fail(str(exc))
    raise exc
