"""The training curves: the distilled network is named as such, not as one more member."""

from __future__ import annotations

from pathlib import Path

from services.learning.curves import member_label, write_training_logs
from services.learning.training import StepLog


def test_the_distilled_network_is_labelled_apart_from_the_members() -> None:
    assert member_label(2, distilled=5) == "member 2"
    assert member_label(5, distilled=None) == "member 5"
    assert member_label(5, distilled=5).startswith("distilled from members 0–4")


def test_training_logs_are_written_with_and_without_a_distilled_network(tmp_path: Path) -> None:
    log = [StepLog(step=s, epoch=0, split=split, mse=1.0 / (s + 1), avg_scaled=1.0, avg_normalized=1.0, lr=1e-3,
                   member=m) for m in range(3) for s in range(4) for split in ("train", "test")]
    for metrics in ({}, {"distilled": {"training_plans": 4, "drawn_candidates": 8}}):
        out = tmp_path / str(len(metrics))
        out.mkdir()
        paths = write_training_logs(out, log, metrics, "title")
        assert [p.name for p in paths] == ["metrics.csv", "metrics.json", "loss_curves.png"]
        assert paths[2].read_bytes().startswith(b"\x89PNG")
