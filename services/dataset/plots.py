"""Makespan distributions as PNG, like thesis Fig. 3.8–3.10: re-plans, and full plans (drop step + re-plan)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

Makespans = dict[str, dict[str, list[int]]]
"""family → {"original": [...], "replan": [...], "full": [...]} (steps)."""


def makespan_histograms(makespans: Makespans, out_dir: Path) -> list[Path]:
    """One PNG per family (originals and re-plans, full plans) and one of all families; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for family, per in sorted(makespans.items()):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        axes[0].hist([per["original"], per["replan"]], bins=30, label=["original", "re-plan"], stacked=True)
        axes[0].set_title(f"{family}: plan makespans")
        axes[1].hist(per["full"] or [0], bins=30, color="tab:green")
        axes[1].set_title(f"{family}: full plans (drop step + re-plan)")
        for ax in axes:
            ax.set_xlabel("makespan (steps)")
            ax.set_ylabel("plans")
        axes[0].legend()
        files.append(_save(fig, out_dir / f"makespan_{family}.png"))
    if makespans:
        fig, ax = plt.subplots(figsize=(6, 4))
        for family, per in sorted(makespans.items()):
            ax.hist(per["original"] + per["replan"], bins=30, histtype="step", label=family, linewidth=1.5)
        ax.set_xlabel("makespan (steps)")
        ax.set_ylabel("plans")
        ax.set_title("plan makespans per family")
        ax.legend()
        files.append(_save(fig, out_dir / "makespan_families.png"))
    return files


def _save(fig: plt.Figure, path: Path) -> Path:
    tmp = path.with_name(f".{path.name}.tmp")
    fig.tight_layout()
    fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path
