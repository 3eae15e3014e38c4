"""The Celery app follows the reliability contract, and the tasks have their stable names and queues."""

from __future__ import annotations

from pathlib import Path

from retamp.settings import Settings
from workers.app import HARD_TIME_LIMIT_S, VISIBILITY_TIMEOUT_S, create_celery
from workers.broker import broker_url
from workers.dispatch import queue_for


def test_the_app_is_json_only_acks_late_prefetch_one_and_time_limited(tmp_path: Path) -> None:
    conf = create_celery(Settings(data=tmp_path, broker_url="redis://127.0.0.1:6379/15")).conf
    assert conf.task_serializer == "json" and conf.accept_content == ["json"]
    assert conf.task_acks_late and conf.task_reject_on_worker_lost
    assert conf.worker_prefetch_multiplier == 1
    assert conf.task_soft_time_limit < conf.task_time_limit == HARD_TIME_LIMIT_S
    assert conf.broker_transport_options["visibility_timeout"] == VISIBILITY_TIMEOUT_S > HARD_TIME_LIMIT_S
    assert conf.task_ignore_result and not conf.result_backend


def test_the_tasks_have_stable_names_and_capped_retries(tmp_path: Path) -> None:
    app = create_celery(Settings(data=tmp_path), eager=True)
    for name in ("retamp.start_job", "retamp.root_unit", "retamp.plan_unit", "retamp.drop_unit"):
        assert app.tasks[name].max_retries == 3
        assert queue_for(name) == "jobs"
    assert queue_for("retamp.train") == "training"


def test_the_default_broker_is_a_file_in_the_data_folder(tmp_path: Path) -> None:
    assert broker_url(Settings(data=tmp_path)) == f"retamp-sqlite+sqlite:///{tmp_path.resolve()}/broker.sqlite"
    assert broker_url(Settings(data=tmp_path, broker_url="redis://r:6379/0")) == "redis://r:6379/0"
