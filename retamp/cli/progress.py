"""Progress display of the long commands, readable in a terminal and in a log.

Rich draws nothing while its console is not a terminal (output redirected to a file, a container's log, a
CI job), so a long command run that way would say nothing until it ends. :class:`LoggedProgress` is rich's
display in a terminal; elsewhere it prints one plain line per task at most every ``interval_s`` seconds,
and once more when the task completes.
"""

from __future__ import annotations

import time
from typing import Any

from rich.console import Console
from rich.progress import Progress, ProgressColumn, Task, TaskID

LOG_INTERVAL_S = 15.0


class LoggedProgress(Progress):
    def __init__(
        self, *columns: str | ProgressColumn, label: str, console: Console, interval_s: float = LOG_INTERVAL_S,
        **kwargs: Any,
    ) -> None:
        super().__init__(*columns, console=console, **kwargs)
        self.label = label
        self.interval_s = interval_s
        self._logged: dict[TaskID, float] = {}
        self._finished: dict[TaskID, float] = {}
        """The total at which each task was logged as complete (a later, larger total goes on logging)."""

    def update(self, task_id: TaskID, **kwargs: Any) -> None:
        super().update(task_id, **kwargs)
        if self.console.is_terminal:
            return
        task = self._tasks[task_id]
        now = time.monotonic()
        finished = task.total is not None and task.completed >= task.total
        if finished and self._finished.get(task_id) == task.total:
            return
        if finished or now - self._logged.get(task_id, -float("inf")) >= self.interval_s:
            self._logged[task_id] = now
            if finished and task.total is not None:
                self._finished[task_id] = task.total
            self.console.print(log_line(self.label, task), highlight=False, markup=False, soft_wrap=True)


def log_line(label: str, task: Task) -> str:
    """``label [fields] done/total (pct) description, elapsed``: what the bar shows, as text."""
    parts = [label, *(str(v) for v in task.fields.values())]
    done = f"{task.completed:g}"
    if task.total is not None:
        done += f"/{task.total:g}"
        if task.total > 0:
            done += f" ({100.0 * task.completed / task.total:.0f} %)"
    parts.append(done)
    if task.description:
        parts.append(task.description)
    elapsed = task.elapsed or 0.0
    parts.append(f"{elapsed:.0f} s elapsed")
    return " ".join(parts[:-1]) + ", " + parts[-1]
