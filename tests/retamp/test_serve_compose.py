"""docker-compose.yml parses, has the services of the deployment, and every command is a real command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from typer.testing import CliRunner

from retamp.cli.main import app

REPO = Path(__file__).resolve().parents[2]
COMPOSE: dict[str, Any] = yaml.safe_load((REPO / "docker-compose.yml").read_text())
SERVICES: dict[str, Any] = COMPOSE["services"]


def test_the_deployment_has_its_services_with_healthchecks() -> None:
    assert set(SERVICES) >= {"api", "worker", "trainer", "redis", "postgres", "prestart"}
    for name in ("api", "worker", "trainer", "redis", "postgres"):
        assert "healthcheck" in SERVICES[name], name
    assert SERVICES["prestart"]["command"] == ["alembic", "upgrade", "head"]
    assert (REPO / "alembic.ini").is_file()
    for name in ("api", "worker", "trainer"):
        assert SERVICES[name]["depends_on"]["prestart"]["condition"] == "service_completed_successfully"
    assert "--queues" in SERVICES["trainer"]["command"] and "training" in SERVICES["trainer"]["command"]
    assert "ports" not in SERVICES["worker"]  # scalable: docker compose up --scale worker=N


@pytest.mark.parametrize("name", [n for n, s in SERVICES.items() if s.get("command", [None])[0] == "retamp"])
def test_every_retamp_command_of_the_compose_file_exists(name: str) -> None:
    command = SERVICES[name]["command"]
    result = CliRunner().invoke(app, [*command[1:], "--help"])
    assert result.exit_code == 0, f"{name}: {' '.join(command)}: {result.output}"


def test_a_misspelled_command_would_fail_the_check() -> None:
    assert CliRunner().invoke(app, ["serve", "--prot", "8000", "--help"]).exit_code != 0
