"""What ``retamp evaluate`` writes: Makespan–Time and MinMakespan–Time figures (like thesis Fig. 4.3),
``summary.json``, ``report.md`` and ``outcomes.json`` (:mod:`services.learning.eval_outcomes`), each file
atomically."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from services.dataset.fsutil import write_durable
from services.learning import eval_outcomes
from services.learning.baseline import BASELINES
from services.learning.curves import save_png
from services.learning.evaluation import (
    ORACLE,
    ORDERS,
    ConfigurationRun,
    EvalParams,
    Evaluation,
    ModelSummary,
    summarise_baseline,
)
from services.learning.jsonable import json_safe

GOALS = {"spearman": 0.8, "kendall": 0.6, "speedup": 5.0, "unified_within": 0.10}


def makespan_figure(run: ConfigurationRun, version: str, title: str, path: Path) -> Path:
    """Three rows (predicted, original, random order), Makespan–Time left and MinMakespan–Time right;
    one colour per repeat; time in ms of cumulative compute; failed attempts leave a gap."""
    fig, axes = plt.subplots(3, 2, figsize=(12, 11), sharex=True)
    letters = "abcdef"
    for row, name in enumerate(ORDERS):
        for r in range(len(run.attempts)):
            times, makespans = run.curve(name, r, version)
            ms = [t * 1000.0 for t in times]
            ys = [math.nan if m is None else float(m) for m in makespans]
            best, mins = math.inf, []
            for y in ys:
                best = min(best, y) if not math.isnan(y) else best
                mins.append(best if best < math.inf else math.nan)
            colour = plt.cm.tab10(r % 10)
            axes[row, 0].plot(ms, ys, ".-", color=colour, linewidth=0.8, markersize=3)
            axes[row, 1].plot(ms, mins, "-", color=colour, linewidth=1.2)
        for col, kind in enumerate(("Makespan", "MinMakespan")):
            ax = axes[row, col]
            ax.set_title(f"({letters[2 * row + col]}) {kind} test_seq_{name}_order")
            ax.set_ylabel("makespan (steps)")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("cumulative compute time (ms)")
    return save_png(fig, title, path)


def ranking_figure(summaries: list[ModelSummary], title: str, path: Path) -> Path:
    """Per held-out configuration, each model's (and the baseline's) Spearman ρ, left, and time-to-best in
    its order beside random order's, right (log scale): one look says where a model beats chance and
    the untrained proxy, and where it does not."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.8))
    n = len(summaries[0].per_configuration) if summaries else 0
    x = np.arange(n)
    width = 0.8 / max(1, len(summaries))
    for j, s in enumerate(summaries):
        rho = [m["spearman"] for m in s.per_configuration]
        ttb = [m["time_to_best_s_predicted"] for m in s.per_configuration]
        left.bar(x + j * width, [_nan(v) for v in rho], width, label=s.version)
        right.plot(x, [_nan(v) for v in ttb], "o-", label=f"in the order of {s.version}")
    if summaries:
        random = [m["time_to_best_s_random"] for m in summaries[0].per_configuration]
        right.plot(x, [_nan(v) for v in random], "k--", marker="s", label="random order")
    left.axhline(GOALS["spearman"], color="grey", linestyle=":", linewidth=1)
    left.set(title="(a) Spearman ρ, predicted vs planned", xlabel="held-out configuration", ylabel="ρ",
             ylim=(-1.05, 1.05), xticks=x + 0.4 - width / 2, xticklabels=[str(i) for i in x])
    right.set(title="(b) time to a plan within 1 % of the best", xlabel="held-out configuration",
              ylabel="compute time (s)", yscale="log", xticks=x)
    for ax in (left, right):
        ax.grid(alpha=0.3)
    left.legend(fontsize=7)
    right.legend(fontsize=7)
    return save_png(fig, title, path)


def goals(summaries: list[ModelSummary]) -> dict[str, Any]:
    """Each model against the issue's goals; the unified model against the best scene model."""
    out: dict[str, Any] = {}
    for s in summaries:
        m = s.medians()
        out[s.version] = {
            "median_spearman_ge_0.8": _ge(m["spearman"], GOALS["spearman"]),
            "median_kendall_ge_0.6": _ge(m["kendall"], GOALS["kendall"]),
            "time_to_best_speedup_ge_5": _ge(m["speedup_of_medians"], GOALS["speedup"]),
        }
    scene_models = [s for s in summaries if s.scope != "unified"]
    for u in (s for s in summaries if s.scope == "unified"):
        if scene_models:
            best = max(scene_models, key=lambda s: _num(s.medians()["spearman"]))
            ref, got = best.medians()["spearman"], u.medians()["spearman"]
            out[u.version]["unified_spearman_within_10pct_of_scene"] = (
                None if math.isnan(ref) or math.isnan(got) else got >= ref - GOALS["unified_within"] * abs(ref)
            )
    return out


def write(
    out_dir: Path, params: EvalParams, evaluation: Evaluation, summaries: list[ModelSummary],
    training: dict[str, Any], wall_s: float, replay_s: float | None = None,
    sources: list[dict[str, Any]] | None = None,
) -> list[Path]:
    """``wall_s``: the wall time of the planning; ``replay_s``: with ``--replay``, the time the models took to
    rank the stored attempts (nothing was planned); ``sources``: the evaluations whose attempts were merged."""
    runs = evaluation.runs
    files = []
    for i, run in enumerate(runs):
        for s in summaries:
            title = (f"{params.family} configuration {i} ({len(run.scene.robots)} robots, {len(run.scene.objects)} "
                     f"objects), model {s.version} ({s.objective})")
            files.append(makespan_figure(run, s.version, title, out_dir / f"makespan_config{i}_{s.version}.png"))
    baselines = [summarise_baseline(runs, b.name) for b in BASELINES]
    oracle = summarise_baseline(runs, ORACLE)
    held_out = f"{len(runs)} held-out configuration{'' if len(runs) == 1 else 's'}"
    files.append(ranking_figure([*summaries, *baselines, oracle], f"{params.family}: {held_out}",
                                out_dir / "ranking.png"))
    repeatability = [r.repeatability() for r in runs]
    summary = {
        "family": params.family,
        "params": params.__dict__,
        "wall_s": round(wall_s, 1),
        # a replay of a small evaluation takes milliseconds: tenths of a second would show it as 0.0
        "replay_s": None if replay_s is None else round(replay_s, 3),
        **({"sources": sources} if sources else {}),
        "planning_s": round(sum(r.planning_s for r in runs), 1),
        "skipped_configurations": [s.__dict__ for s in evaluation.skipped],
        "configurations": [
            {"configuration_id": r.scene.content_hash(), "seed": r.scene.seed, "robots": len(r.scene.robots),
             "objects": len(r.scene.objects), "space_size": r.space_size, "candidates": len(r.candidates),
             "valid_attempts": sum(a.makespan is not None for rep in r.attempts for a in rep),
             "attempts": sum(len(rep) for rep in r.attempts), "repeat_spearman": rep_rho}
            for r, rep_rho in zip(runs, repeatability, strict=True)
        ],
        "median_repeat_spearman": _median(repeatability),
        "models": {s.version: {"scope": s.scope, "objective": s.objective, "medians": s.medians(),
                               "per_configuration": s.per_configuration} for s in summaries},
        **{b.key: {"name": b.name, "medians": s.medians(), "per_configuration": s.per_configuration}
           for b, s in zip(BASELINES, baselines, strict=True)},
        "oracle": {"name": ORACLE, "medians": oracle.medians(), "per_configuration": oracle.per_configuration},
        "goals": goals(summaries),
        "training": training,
    }
    path = out_dir / "summary.json"
    write_durable(path, (json.dumps(json_safe(summary), indent=2) + "\n").encode())
    files.append(path)
    path = out_dir / "report.md"
    write_durable(path, report_md(summary).encode())
    files.append(path)
    path = out_dir / eval_outcomes.FILE
    outcomes = eval_outcomes.to_json(params, evaluation, wall_s, sources)
    write_durable(path, (json.dumps(json_safe(outcomes)) + "\n").encode())
    files.append(path)
    return files


def report_md(summary: dict[str, Any]) -> str:
    p = summary["params"]
    lines = [
        f"# Ranking evaluation: {summary['family']}",
        "",
        f"{len(summary['configurations'])} held-out configurations, up to {p['candidates']} candidate sequences "
        f"each, {p['repeats']} repeats; every candidate planned from scratch once per repeat "
        f"(limit {p['sequence_budget_s']} s per sequence); planning took {summary['planning_s']} s of "
        f"{summary['wall_s']} s wall time"
        + (f" ({p['workers']} worker processes side by side)." if p.get("workers", 1) > 1 else ".")
        + ("" if summary.get("replay_s") is None else
           f" These attempts were stored by that evaluation and ranked again "
           f"{'by the models' if summary['models'] else 'by the baselines alone'} here in "
           f"{summary['replay_s']} s, planning nothing."),
        "",
        *_sources_md(summary.get("sources")),
        *_skipped_md(summary["skipped_configurations"], p["min_valid"]),
        "## Training data",
        "",
    ]
    for version, t in summary["training"].items():
        lines.append(
            f"- `{version}` ({t.get('scope')}, {t.get('objective')}): {t.get('plans')} successful plans of "
            f"{t.get('configurations')} configurations ({t.get('root_configurations')} originals with their drops; "
            f"{t.get('train_plans')} train / {t.get('test_plans')} test plans); the planner spent "
            f"{t.get('planner_s')} s of compute on the {t.get('attempts')} attempts behind them."
        )
    lines += ["", "## Medians over configurations", "",
              "| model | objective | ρ | τ | top-1 regret | ttb predicted (s) | ttb original (s) | ttb random (s) | "
              "speedup (random/predicted) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for version, m in summary["models"].items():
        lines.append(_row(f"`{version}`", m["objective"], m["medians"]))
    for b in BASELINES:
        lines.append(_row(f"baseline: {b.label}, untrained", "–", summary[b.key]["medians"]))
    lines.append(_row("oracle: median planned makespan of the other repeats", "–", summary["oracle"]["medians"]))
    lines += ["", "The planner's own repeatability (median over configurations of ρ between one repeat's makespans "
              f"and the median of the others'): {_f(summary['median_repeat_spearman'])}.", "", "## Goals", ""]
    for version, g in summary["goals"].items():
        lines.append(f"- `{version}`: " + ", ".join(f"{k}: {_yes(v)}" for k, v in g.items()))
    lines += ["", f"The oracle's order finds the best plan {_f(summary['oracle']['medians']['speedup_of_medians'])}× "
              "sooner than random order: what any ranking can gain on these configurations, since even the "
              "candidate best on the other repeats is not always best on this one."]
    lines += ["", "Time-to-best: compute time until a plan within 1 % of the repeat's best makespan is found, the "
              "median over repeats, then over configurations. ρ and τ compare predictions with each candidate's "
              "median planned makespan over repeats (candidates never planned left out).", ""]
    return "\n".join(lines)


def _row(label: str, objective: str, d: dict[str, float]) -> str:
    return (
        f"| {label} | {objective} | {_f(d['spearman'])} | {_f(d['kendall'])} | {_f(d['top1_regret'])} "
        f"| {_f(d['time_to_best_s_predicted'])} | {_f(d['time_to_best_s_original'])} "
        f"| {_f(d['time_to_best_s_random'])} | {_f(d['speedup_of_medians'])} |"
    )


def _sources_md(sources: list[dict[str, Any]] | None) -> list[str]:
    if not sources:
        return []
    listed = "; ".join(
        f"`{s['folder']}` (seed {s['seed']}, {s['configs']} configurations, {s['wall_s']:.0f} s wall)" for s in sources
    )
    return [f"The configurations come from {len(sources)} evaluations planned alike, reported here as one set: "
            f"{listed}; the wall time above is their sum.", ""]


def _skipped_md(skipped: list[dict[str, Any]], min_valid: int) -> list[str]:
    if not skipped:
        return [f"No configuration drawn had fewer than {min_valid} validly planned candidates in its first repeat.",
                ""]
    listed = "; ".join(
        f"seed {s['seed']}: {s['valid']} of {s['candidates']} (space {s['space_size']})" for s in skipped
    )
    return [f"{len(skipped)} configurations drawn before these were replaced, because fewer than {min_valid} of "
            f"their candidates were planned validly in the first repeat: {listed}.", ""]


def _f(x: Any) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"


def _yes(v: Any) -> str:
    return "n/a" if v is None else "met" if v else "not met"


def _ge(x: float, goal: float) -> bool | None:
    return None if math.isnan(x) else x >= goal


def _nan(x: Any) -> float:
    return math.nan if x is None else float(x)


def _median(values: list[float]) -> float:
    kept = [v for v in values if not math.isnan(v)]
    return float(np.median(kept)) if kept else math.nan


def _num(x: float) -> float:
    return -math.inf if math.isnan(x) else x
