"""The progress display writes plain lines where its console is not a terminal (a log), and nothing extra
where it is."""

from __future__ import annotations

import io

from rich.console import Console
from rich.progress import BarColumn, TextColumn

from retamp.cli.progress import LoggedProgress


def _console(terminal: bool) -> tuple[Console, io.StringIO]:
    out = io.StringIO()
    return Console(file=out, force_terminal=terminal, width=100), out


def test_a_log_gets_a_line_per_interval_and_one_when_the_task_completes() -> None:
    console, out = _console(terminal=False)
    with LoggedProgress(TextColumn("x"), BarColumn(), label="train", console=console, interval_s=3600) as progress:
        bar = progress.add_task("", total=4, family="husky")
        for done in range(1, 5):
            progress.update(bar, completed=done, description=f"step {done}")
        progress.update(bar, completed=4, description="again")
    lines = [line for line in out.getvalue().splitlines() if line.startswith("train")]
    assert len(lines) == 2, out.getvalue()
    assert lines[0].startswith("train husky 1/4 (25 %) step 1, ")
    assert lines[1].startswith("train husky 4/4 (100 %) step 4, ") and lines[1].endswith("s elapsed")


def test_every_update_is_logged_with_no_interval_and_an_open_total_shows_the_count() -> None:
    console, out = _console(terminal=False)
    with LoggedProgress(BarColumn(), label="job", console=console, interval_s=0.0) as progress:
        bar = progress.add_task("queued", total=None)
        progress.update(bar, completed=2)
        progress.update(bar, completed=3, total=5, description="running")
    lines = [line for line in out.getvalue().splitlines() if line.startswith("job")]
    assert lines[0].startswith("job 2 queued, ") and lines[1].startswith("job 3/5 (60 %) running, ")


def test_a_terminal_gets_rich_display_and_no_log_lines() -> None:
    console, out = _console(terminal=True)
    with LoggedProgress(BarColumn(), label="train", console=console, interval_s=0.0, transient=True) as progress:
        bar = progress.add_task("", total=2)
        progress.update(bar, completed=1)
    assert "train 1/2" not in out.getvalue()


def test_a_task_whose_total_grows_after_it_completed_goes_on_logging() -> None:
    console, out = _console(terminal=False)
    with LoggedProgress(BarColumn(), label="train", console=console, interval_s=3600) as progress:
        bar = progress.add_task("", total=2)
        progress.update(bar, completed=2, total=2)
        progress.update(bar, completed=2, total=2)
        progress.update(bar, completed=3, total=5)
        progress.update(bar, completed=5, total=5)
    lines = [line.split(",")[0] for line in out.getvalue().splitlines() if line.startswith("train")]
    assert lines == ["train 2/2 (100 %)", "train 5/5 (100 %)"]
