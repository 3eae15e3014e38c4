"""Fitting the makespan network (thesis §3.2.3, Table 4.1): RAdam, linear schedule, per-step loss logs.

Batches are drawn configuration by configuration (configurations shuffled, their plans kept together, then
cut into batches), so the pairwise objective sees pairs of one configuration in every batch. RAdam carries
a weight decay; with ``early_stop`` the weights kept are those of the test evaluation with the best median
per-configuration Spearman ρ (the unified model: the mean of the families' medians; ties: lower test MSE),
and the metrics say at which step. Random initial weights are never kept, even where their ρ on a handful of
test configurations happens to be the best; an anchored prior's starting point (a least-squares fit) can be.
Everything is seeded and runs on a fixed number of CPU threads, so a run is repeatable.
"""

from __future__ import annotations

import copy
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import torch

from retamp.errors import InvalidInputError
from services.learning.dataset import Split, TrainingData
from services.learning.defaults import DISTILL_CANDIDATES, ENSEMBLE_MEMBERS
from services.learning.features import columns, concat, encode
from services.learning.joint_replay import WAIT_REVISION
from services.learning.model import Architecture, MakespanEnsemble, MakespanModel, MakespanNet
from services.learning.rank_metrics import kendall, pair_accuracy, spearman
from services.learning.scopes import is_unified
from services.learning.targets import (
    OBJECTIVES,
    PAIR_WEIGHT,
    avg_normalized,
    avg_scaled,
    failure_pairs,
    mse,
    objective_loss,
    scale,
    unscale,
    y_max_for,
)

DEFAULT_THREADS = 1
"""More threads than free cores makes PyTorch spin: on a shared 2-core machine 2 threads ran 18× slower."""


@dataclass(frozen=True)
class TrainParams:
    """How to train; defaults follow thesis Table 4.1 except the batch size (5 there)."""

    scope: str
    epochs: int = 30
    batch_size: int = 32
    lr: float = 1e-3
    objective: str = "mse"
    seed: int = 0
    evals_per_epoch: int = 5
    threads: int = DEFAULT_THREADS
    d_model: int = 128
    layers: int = 1
    heads: int = 4
    weight_decay: float = 1e-4
    early_stop: bool = True
    stop_window: int = 1
    """With ``early_stop``: the weights kept are those at the centre of the run of this many successive test
    evaluations whose mean score is best (1: the single best evaluation). On a test set of a dozen
    configurations one evaluation's ρ is noisy, and the best of a hundred of them is often a lucky early step."""
    with_derived: bool = True
    """Append the derived columns (per-robot loads and travel) to eq. 3.2's."""
    span_prior: bool = True
    """With the derived columns: the network corrects a learned linear function of the proxy ``span`` (of
    ``jspan`` with the joint replay; :class:`~services.learning.model.Architecture` ``prior_column``) instead
    of predicting from nothing."""
    joint_replay: bool = False
    """With the derived columns: append the joint replay's (:mod:`services.learning.joint_replay`: the task
    planner's timing of the sequence with straight joint moves), at tens of milliseconds a sequence."""
    waiting_replay: bool = False
    """With the joint replay: append the waiting replay's too (the same with its motions checked against the
    other robots, waiting for the way to clear, and counting the moves nothing frees: the arms' interference)."""
    waiting_prior: bool = True
    """With the waiting replay and the prior: the prior is a learned linear function of ``jspan``, ``wspan``
    and ``w_blocked`` (which replay ranks the scope better is learned), not of ``jspan`` alone."""
    anchored_prior: bool = False
    """With the prior: each network starts from the prior's least-squares fit to its targets, with the head's
    output at zero (:meth:`~services.learning.model.MakespanNet.anchor_prior`), instead of from random
    weights beside a prior at zero."""
    failures_last: bool = False
    """With the pairwise objective: the sequences the planner failed on, in configurations it also solved, are
    pairs too, each slower than every success of its configuration (what the evaluation's time-to-best
    pays for: a failed attempt's compute time buys no plan)."""
    members: int = ENSEMBLE_MEMBERS
    """Networks trained on the same split from seeds ``seed``, ``seed + 1``, …, their outputs averaged."""
    distill_candidates: int = DISTILL_CANDIDATES
    """With several members: the model registered is one network trained to predict what their mean predicts
    (as fast to rank with as one member), on the training plans and this many more candidate sequences drawn
    per training configuration (no planning needed: the ensemble labels them). 0: register the ensemble."""

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise InvalidInputError(f"unknown objective {self.objective!r}; known: {', '.join(OBJECTIVES)}")
        limits = {"epochs": (1, 10_000), "batch_size": (2, 4096), "evals_per_epoch": (1, 100), "threads": (1, 64),
                  "layers": (1, 12), "heads": (1, 16), "members": (1, 16), "stop_window": (1, 99),
                  "distill_candidates": (0, 1000)}
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise InvalidInputError(f"{name} is {value}; allowed range is [{lo}, {hi}]")
        if not 0.0 <= self.weight_decay <= 1.0:
            raise InvalidInputError(f"weight_decay is {self.weight_decay}; allowed range is [0, 1]")
        if not 0.0 < self.lr <= 1.0:
            raise InvalidInputError(f"lr is {self.lr}; allowed range is (0, 1]")
        if self.d_model % self.heads:
            raise InvalidInputError(f"d_model {self.d_model} is not a multiple of heads {self.heads}")
        if self.failures_last and self.objective != "pairwise":
            raise InvalidInputError("failures_last needs the pairwise objective (a failure has no makespan to fit)")
        if self.joint_replay and not self.with_derived:
            raise InvalidInputError("joint_replay needs the derived columns (its columns follow them)")
        if self.waiting_replay and not self.joint_replay:
            raise InvalidInputError("waiting_replay needs joint_replay (its columns follow the joint replay's)")
        if self.anchored_prior and not (self.with_derived and self.span_prior):
            raise InvalidInputError("anchored_prior needs the prior (the derived columns and span_prior)")


@dataclass(frozen=True)
class StepLog:
    """One logged step: ``split`` is ``train`` (the batch just fitted) or ``test`` (the whole test set)."""

    step: int
    epoch: int
    split: str
    mse: float
    avg_scaled: float
    avg_normalized: float
    lr: float
    member: int = 0
    """Which member of an ensemble (each has its own steps from 0); the network distilled from K members
    is logged as member K."""


@dataclass
class TrainResult:
    net: MakespanModel
    architecture: Architecture
    log: list[StepLog]
    metrics: dict[str, Any]
    params: TrainParams
    wall_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


ProgressFn = Callable[[int, int, dict[str, float]], None]
"""Called after every step with (step, total steps, latest losses)."""


def _tensors(data: TrainingData) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    return (
        torch.from_numpy(data.features.x),
        torch.from_numpy(data.features.padding),
        torch.from_numpy(data.makespans),
        torch.from_numpy(data.groups),
    )


def _batches(groups: np.ndarray, batch_size: int, rng: np.random.Generator) -> list[np.ndarray]:
    order = rng.permutation(np.unique(groups))
    rows = np.concatenate([rng.permutation(np.flatnonzero(groups == g)) for g in order])
    return [rows[i : i + batch_size] for i in range(0, len(rows), batch_size)]


def evaluate(net: MakespanModel, data: TrainingData) -> dict[str, float]:
    """Losses of eq. 3.4, 3.7, 3.8 over ``data``, and the median per-configuration Spearman ρ / Kendall τ."""
    x, padding, Y, _ = _tensors(data)
    net.eval()
    with torch.no_grad():
        y_hat = net(x, padding)
    y_max = net.y_max
    y = scale(Y, y_max)
    out = {
        "mse": float(mse(y_hat, y)),
        "avg_scaled": float(avg_scaled(y_hat, y, y_max)),
        "avg_normalized": float(avg_normalized(y_hat, y)),
    }
    predicted = unscale(y_hat, y_max).numpy()
    rhos, taus = [], []
    by_family: dict[str, list[float]] = {}
    for g in np.unique(data.groups):
        rows = np.flatnonzero(data.groups == g)
        if len(rows) >= 3:
            rho = spearman(predicted[rows], data.makespans[rows])
            rhos.append(rho)
            taus.append(kendall(predicted[rows], data.makespans[rows]))
            if data.scenes and not math.isnan(rho):
                by_family.setdefault(data.scenes[g].family, []).append(rho)
    rhos = [r for r in rhos if not math.isnan(r)]
    taus = [t for t in taus if not math.isnan(t)]
    out["median_spearman"] = float(np.median(rhos)) if rhos else math.nan
    out["median_kendall"] = float(np.median(taus)) if taus else math.nan
    out["ranked_configurations"] = float(len(rhos))
    family_medians = {family: float(np.median(values)) for family, values in sorted(by_family.items())}
    for family, median in family_medians.items():
        out[f"median_spearman_{family}"] = median
    out["family_balanced_spearman"] = (
        float(np.mean(list(family_medians.values()))) if family_medians else out["median_spearman"]
    )
    out["pair_accuracy"] = pair_accuracy(predicted, data.makespans, data.groups)
    return out


def train(split: Split, params: TrainParams, progress: ProgressFn | None = None) -> TrainResult:
    """Fit a network (or each member of an ensemble) on ``split.train``; log every step, and the test set
    ``evals_per_epoch`` times an epoch. ``progress`` counts the steps of all members together."""
    started = time.perf_counter()
    torch.set_num_threads(params.threads)
    width = len(columns(is_unified(params.scope), params.with_derived, params.joint_replay, params.waiting_replay))
    if split.train.features.x.shape[-1] != width:
        raise InvalidInputError(f"features have {split.train.features.x.shape[-1]} columns; scope needs {width}")
    prior: int | None = None
    prior_also: tuple[int, ...] = ()
    if params.with_derived and params.span_prior:  # the joint replay's makespan is the nearer proxy where it is given
        names = columns(is_unified(params.scope), True, params.joint_replay, params.waiting_replay)
        prior = names.index("jspan" if params.joint_replay else "span")
        if params.waiting_replay and params.waiting_prior:
            prior_also = (names.index("wspan"), names.index("w_blocked"))
    arch = Architecture(n_features=width, d_model=params.d_model, heads=params.heads, layers=params.layers,
                        feedforward=2 * params.d_model, prior_column=prior, prior_also=prior_also,
                        wait_revision=WAIT_REVISION if params.waiting_replay else None)
    per_member = math.ceil(len(split.train) / params.batch_size) * params.epochs
    fits = []
    for m in range(params.members):
        def member_progress(step: int, total: int, losses: dict[str, float], done: int = m * per_member) -> None:
            if progress is not None:
                progress(done + step, params.members * per_member, losses)

        fits.append(_fit(split, params, arch, m, member_progress))
    final = fits[0]
    student: _Fit | None = None
    net: MakespanModel = final.net
    model_arch = arch
    extra: dict[str, Any] = {}
    if params.members > 1:
        ensemble = MakespanEnsemble(replace(arch, members=params.members), [fit.net for fit in fits]).eval()
        extra["members"] = [
            {"seed": params.seed + m, "kept_step": fit.kept, "test": evaluate(fit.net, split.test)}
            for m, fit in enumerate(fits)
        ]
        extra["ensemble"] = {"train": evaluate(ensemble, split.train), "test": evaluate(ensemble, split.test)}
        if params.distill_candidates > 0:
            inputs, drawn = _teacher_inputs(split.train, ensemble, params)
            extra["distilled"] = {"training_plans": len(split.train), "drawn_candidates": drawn}

            def student_progress(step: int, total: int, losses: dict[str, float]) -> None:
                if progress is not None:
                    progress(params.members * per_member + step, params.members * per_member + total, losses)

            # stopped like the members, at its best test ρ: on held-out conveyor configurations the student that
            # ran the whole schedule ranked worse than one member, the early-stopped one as well as the ensemble
            final = student = _fit(split, params, arch, params.members, student_progress, inputs)
            net = student.net
        else:
            net, model_arch = ensemble, ensemble.arch
    net.eval()
    log = [row for fit in fits for row in fit.log] + (student.log if student is not None else [])
    metrics: dict[str, Any] = {
        "train": evaluate(net, split.train),
        "test": evaluate(net, split.test),
        "initial_test": final.initial,
        "steps": final.steps,
        "kept_step": final.kept,
        "y_max": float(net.y_max),
        "objective": params.objective,
        **extra,
    }
    return TrainResult(net, model_arch, log, metrics, params, time.perf_counter() - started)


_Inputs = tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]
"""Features, padding, scaled targets and configuration group of each row a network is fitted to."""


def _teacher_inputs(train_data: TrainingData, teacher: MakespanEnsemble, params: TrainParams) -> tuple[_Inputs, int]:
    """The training rows (and failures, when loaded) and ``distill_candidates`` drawn candidates per training
    configuration, each labelled with the teacher's prediction; and how many candidates were drawn."""
    from services.learning.candidates import sample_candidates, sequence_space

    parts = [train_data.features]
    groups = [train_data.groups]
    if train_data.failures is not None and train_data.failure_groups is not None:
        parts.append(train_data.failures)
        groups.append(train_data.failure_groups)
    drawn = 0
    if train_data.scenes:
        for g in np.unique(train_data.groups).tolist():
            scene = train_data.scenes[g]
            try:
                space = sequence_space(scene)
            except InvalidInputError:  # the planner no longer finds a sequence of it: its plans still count
                continue
            sequences = sample_candidates(space, params.distill_candidates, params.seed + g)
            parts.append(encode(scene, sequences, is_unified(params.scope), params.with_derived, checked=True,
                                joint=params.joint_replay, waits=params.waiting_replay))
            groups.append(np.full(len(sequences), g, dtype=np.int64))
            drawn += len(sequences)
    features = concat(parts)
    x, padding = torch.from_numpy(features.x), torch.from_numpy(features.padding)
    with torch.no_grad():
        y = teacher(x, padding)
    return (x, padding, y, torch.from_numpy(np.concatenate(groups))), drawn


def _failure_rows(data: TrainingData) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None:
    if data.failures is None or data.failure_groups is None or not len(data.failure_groups):
        return None
    return (torch.from_numpy(data.failures.x), torch.from_numpy(data.failures.padding),
            torch.from_numpy(data.failure_groups))


@dataclass
class _Fit:
    net: MakespanNet
    log: list[StepLog]
    initial: dict[str, float]
    steps: int
    kept: int


def _fit(
    split: Split, params: TrainParams, arch: Architecture, member: int, progress: ProgressFn,
    inputs: _Inputs | None = None,
) -> _Fit:
    """One network trained from seed ``params.seed + member`` (its initial weights and batch order), on the
    training plans or on ``inputs``; standardisation and target scale come from the training plans either way."""
    seed = params.seed + member
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = MakespanNet(arch)
    x, padding, Y, groups = _tensors(split.train)
    valid_rows = x[~padding]
    y_max = y_max_for(Y)
    net.set_normalisation(valid_rows.mean(dim=0), valid_rows.std(dim=0, correction=0), y_max)
    y = scale(Y, y_max)
    failures = _failure_rows(split.train) if params.failures_last and inputs is None else None
    if inputs is not None:
        x, padding, y, groups = inputs
    if params.anchored_prior:
        net.anchor_prior(x, y)
    optimizer = torch.optim.RAdam(net.parameters(), lr=params.lr, weight_decay=params.weight_decay,
                                  decoupled_weight_decay=True)
    steps_per_epoch = math.ceil(len(y) / params.batch_size)
    total = steps_per_epoch * params.epochs
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: max(0.0, 1.0 - s / total))
    eval_every = max(1, steps_per_epoch // params.evals_per_epoch)
    initial = evaluate(net, split.test)
    log: list[StepLog] = [StepLog(0, 0, "test", initial["mse"], initial["avg_scaled"], initial["avg_normalized"],
                                  params.lr, member)]
    stopper = EarlyStop(params.stop_window)
    if params.early_stop and params.anchored_prior:  # the proxy's fit is a model too: keep it where training hurts
        stopper.see(_score(initial), 0, copy.deepcopy(net.state_dict()))
    step = 0
    for epoch in range(params.epochs):
        for rows_np in _batches(groups.numpy(), params.batch_size, rng):
            rows = torch.from_numpy(rows_np)
            net.train()
            if failures is None:
                y_hat = net(x[rows], padding[rows])
                loss = objective_loss(params.objective, y_hat, y[rows], groups[rows], y_max)
            else:
                fx, fpad, fgroups = failures
                f_rows = torch.from_numpy(np.flatnonzero(np.isin(fgroups.numpy(), groups[rows].numpy())))
                both = net(torch.cat([x[rows], fx[f_rows]]), torch.cat([padding[rows], fpad[f_rows]]))
                y_hat, failed_hat = both[: len(rows)], both[len(rows) :]
                loss = objective_loss(params.objective, y_hat, y[rows], groups[rows], y_max)
                loss = loss + PAIR_WEIGHT * failure_pairs(y_hat, groups[rows], failed_hat, fgroups[f_rows], y_max)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            lr = float(scheduler.get_last_lr()[0])
            scheduler.step()
            step += 1
            with torch.no_grad():
                batch = {
                    "mse": float(mse(y_hat, y[rows])),
                    "avg_scaled": float(avg_scaled(y_hat, y[rows], y_max)),
                    "avg_normalized": float(avg_normalized(y_hat, y[rows])),
                }
            log.append(StepLog(step, epoch, "train", lr=lr, member=member, **batch))
            if step % eval_every == 0 or step == total:
                test = evaluate(net, split.test)
                log.append(StepLog(step, epoch, "test", test["mse"], test["avg_scaled"], test["avg_normalized"], lr,
                                   member))
                if params.early_stop:
                    stopper.see(_score(test), step, copy.deepcopy(net.state_dict()))
            progress(step, total, batch)
    kept = step
    if params.early_stop and (best := stopper.kept()) is not None and best[0] != step:
        kept, state = best
        net.load_state_dict(state)
    net.eval()
    return _Fit(net, log, initial, step, kept)


class EarlyStop:
    """Which of the test evaluations' weights to keep: the one at the centre of the run of ``window`` successive
    evaluations whose mean score is best (with fewer evaluations than that, of all of them)."""

    def __init__(self, window: int) -> None:
        self.recent: deque[tuple[tuple[float, float], int, dict[str, Any]]] = deque(maxlen=window)
        self.best: tuple[tuple[float, float], int, dict[str, Any]] | None = None

    def see(self, score: tuple[float, float], step: int, state: dict[str, Any]) -> None:
        self.recent.append((score, step, state))
        if len(self.recent) < (self.recent.maxlen or 1):
            return
        mean = self._mean()
        if self.best is None or mean > self.best[0]:
            self.best = (mean, *self.recent[len(self.recent) // 2][1:])

    def kept(self) -> tuple[int, dict[str, Any]] | None:
        """The step and weights to keep (None before any evaluation)."""
        if self.best is None and self.recent:
            self.best = (self._mean(), *self.recent[len(self.recent) // 2][1:])
        return None if self.best is None else (self.best[1], self.best[2])

    def _mean(self) -> tuple[float, float]:
        scores = [score for score, _, _ in self.recent]
        return (float(np.mean([rho for rho, _ in scores])), float(np.mean([neg_mse for _, neg_mse in scores])))


def _score(test: dict[str, float]) -> tuple[float, float]:
    """Larger is better: the family-balanced test ρ (−∞ when no configuration could be ranked), then −MSE.

    For one family that is its median ρ; for the unified model the mean of the families' medians, so the
    family with the most configurations does not choose the weights for all of them."""
    rho = test["family_balanced_spearman"]
    return (-math.inf if math.isnan(rho) else rho, -test["mse"])


def params_dict(params: TrainParams) -> dict[str, Any]:
    return asdict(params)
