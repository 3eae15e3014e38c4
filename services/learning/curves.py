"""Training logs on disk: ``metrics.csv`` (every step), ``metrics.json`` (final) and loss curves like Fig. 4.2."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from services.dataset.fsutil import write_durable
from services.learning.jsonable import json_safe
from services.learning.training import StepLog

SMOOTHING = 0.9
"""Weight of the past in the exponential smoothing of the dark curves (as TensorBoard's 0.9)."""
PANELS = (
    ("train", "mse", "(a) Loss/train (MSE)"),
    ("train", "avg_scaled", "(b) Loss/avg_unorm_train (steps)"),
    ("train", "avg_normalized", "(c) Loss/avg_norm_train"),
    ("test", "avg_scaled", "(d) Loss/avg_unorm_test (steps)"),
    ("test", "avg_normalized", "(e) Loss/avg_norm_test"),
    ("test", "mse", "(f) Loss/test (MSE)"),
)

MEMBER_COLOURS = (("tab:green", "darkgreen"), ("tab:blue", "navy"), ("tab:orange", "saddlebrown"),
                  ("tab:purple", "indigo"), ("tab:red", "darkred"), ("tab:gray", "black"))
"""(raw, smoothed) colours of ensemble members, in turn."""


def smooth(values: Sequence[float], weight: float = SMOOTHING) -> list[float]:
    out: list[float] = []
    last: float | None = None
    for v in values:
        last = v if last is None else weight * last + (1.0 - weight) * v
        out.append(last)
    return out


def log_csv(log: Sequence[StepLog]) -> bytes:
    buf = io.StringIO()
    names = [f.name for f in fields(StepLog)]
    writer = csv.DictWriter(buf, fieldnames=names)
    writer.writeheader()
    for row in log:
        writer.writerow(asdict(row))
    return buf.getvalue().encode()


def member_label(member: int, distilled: int | None) -> str:
    """The legend entry of one network: a member of the ensemble, or the network distilled from them (whose
    train losses are against the ensemble's predictions, its test losses against the plans, as the members')."""
    if member == distilled:
        return f"distilled from members 0–{member - 1} (train: vs their mean)"
    return f"member {member}"


def loss_figure(log: Sequence[StepLog], title: str, path: Path, distilled: int | None = None) -> Path:
    """Six panels: train MSE, train eq. 3.7 and 3.8, test eq. 3.7 and 3.8, test MSE; raw light, smoothed dark;
    one colour per member of an ensemble (``distilled``: the member index of the network distilled from them)."""
    fig, axes = plt.subplots(2, 3, figsize=(14, 7))
    members = sorted({r.member for r in log})
    for ax, (split, key, label) in zip(axes.flat, PANELS, strict=True):
        for m in members:
            rows = [r for r in log if r.split == split and r.member == m]
            steps = np.array([r.step for r in rows])
            values = [float(getattr(r, key)) for r in rows]
            light, dark = MEMBER_COLOURS[m % len(MEMBER_COLOURS)]
            ax.plot(steps, values, color=light, alpha=0.3, linewidth=1)
            legend = member_label(m, distilled) if len(members) > 1 else None
            ax.plot(steps, smooth(values), color=dark, linewidth=1.5, label=legend)
        if len(members) > 1:
            ax.legend(fontsize=7)
        ax.set_title(label)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
    return save_png(fig, title, path, dpi=100)


def save_png(fig: Figure, title: str, path: Path, dpi: int = 90) -> Path:
    """Title, lay out, write the PNG durably (all at once: a reader never sees half of it) and close."""
    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    write_durable(path, buf.getvalue())
    return path


def write_training_logs(out_dir: Path, log: Sequence[StepLog], metrics: dict[str, Any], title: str) -> list[Path]:
    """Write the three files into ``out_dir`` (each atomically); returns their paths."""
    csv_path, json_path, png_path = out_dir / "metrics.csv", out_dir / "metrics.json", out_dir / "loss_curves.png"
    write_durable(csv_path, log_csv(log))
    write_durable(json_path, (json.dumps(json_safe(metrics), indent=2) + "\n").encode())
    distilled = max(r.member for r in log) if "distilled" in metrics and log else None
    loss_figure(log, title, png_path, distilled)
    return [csv_path, json_path, png_path]
