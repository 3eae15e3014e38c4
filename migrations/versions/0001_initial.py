"""Initial index: configurations, files, plans, jobs, models, datasets, splits.

Revision ID: 0001
Revises:
Create Date: 2026-12-13

Frozen copy of the tables that ``services/dataset/tables.py`` derives from ``schemas/records.py`` at this
revision (generated with ``alembic revision --autogenerate``); a test compares a migrated database with
the current metadata, so a record change without a new revision fails.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

FAMILY_CHECK = "family IN ('random', 'husky', 'conveyor', 'shelf')"


def _id(name: str, nullable: bool = False) -> sa.Column:
    return sa.Column(name, sa.String(length=64), nullable=nullable)


def _created(name: str = "created") -> sa.Column:
    return sa.Column(name, sa.DateTime(timezone=True), nullable=False)


def upgrade() -> None:
    op.create_table(
        "configurations",
        _id("configuration_id"),
        sa.Column("family", sa.String(length=8), nullable=False),
        sa.Column("n_robots", sa.BigInteger(), nullable=False),
        sa.Column("n_objects", sa.BigInteger(), nullable=False),
        sa.Column("scene", sa.Text(), nullable=False),
        _id("parent_plan_id", nullable=True),
        sa.Column("drop_step", sa.BigInteger(), nullable=True),
        sa.Column("feasible", sa.Boolean(), nullable=False),
        sa.Column("infeasible_reason", sa.Text(), nullable=True),
        _created(),
        sa.CheckConstraint(FAMILY_CHECK, name=op.f("ck_configurations_family")),
        sa.PrimaryKeyConstraint("configuration_id", name=op.f("pk_configurations")),
    )
    op.create_index(op.f("ix_configurations_family"), "configurations", ["family"])
    op.create_index(op.f("ix_configurations_parent_plan_id"), "configurations", ["parent_plan_id"])

    op.create_table(
        "files",
        sa.Column("file", sa.String(length=512), nullable=False),
        _id("sha256"),
        sa.Column("bytes", sa.BigInteger(), nullable=False),
        sa.Column("rows", sa.BigInteger(), nullable=False),
        _created(),
        sa.PrimaryKeyConstraint("file", name=op.f("pk_files")),
    )

    op.create_table(
        "plans",
        _id("plan_id"),
        _id("configuration_id"),
        _id("parent_plan_id", nullable=True),
        sa.Column("drop_step", sa.BigInteger(), nullable=True),
        sa.Column("family", sa.String(length=8), nullable=False),
        sa.Column("n_robots", sa.BigInteger(), nullable=False),
        sa.Column("n_objects", sa.BigInteger(), nullable=False),
        sa.Column("sequence", sa.Text(), nullable=False),
        sa.Column("makespan", sa.BigInteger(), nullable=True),
        sa.Column("full_makespan", sa.BigInteger(), nullable=True),
        sa.Column("planning_time_s", sa.Double(), nullable=False),
        sa.Column("status", sa.String(length=10), nullable=False),
        sa.Column("failure_reason", sa.Text(), nullable=True),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("code_version", sa.String(length=64), nullable=False),
        sa.Column("file", sa.String(length=512), nullable=True),
        sa.Column("row_group", sa.BigInteger(), nullable=True),
        _id("sha256", nullable=True),
        _created(),
        sa.CheckConstraint(FAMILY_CHECK, name=op.f("ck_plans_family")),
        sa.CheckConstraint("status IN ('success', 'failed', 'aborted', 'infeasible')", name=op.f("ck_plans_status")),
        sa.ForeignKeyConstraint(
            ["configuration_id"],
            ["configurations.configuration_id"],
            name=op.f("fk_plans_configuration_id_configurations"),
        ),
        sa.ForeignKeyConstraint(["file"], ["files.file"], name=op.f("fk_plans_file_files")),
        sa.ForeignKeyConstraint(
            ["parent_plan_id"],
            ["plans.plan_id"],
            name=op.f("fk_plans_parent_plan_id_plans"),
            deferrable=True,
            initially="DEFERRED",
        ),
        sa.PrimaryKeyConstraint("plan_id", name=op.f("pk_plans")),
    )
    for column in ("configuration_id", "family", "makespan", "parent_plan_id", "status"):
        op.create_index(op.f(f"ix_plans_{column}"), "plans", [column])

    op.create_table(
        "jobs",
        sa.Column("job_id", sa.String(length=64), nullable=False),
        sa.Column("kind", sa.String(length=32), nullable=False),
        sa.Column("params", sa.Text(), nullable=False),
        sa.Column("state", sa.String(length=9), nullable=False),
        sa.Column("done", sa.BigInteger(), nullable=False),
        sa.Column("total", sa.BigInteger(), nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        _created(),
        _created("updated"),
        sa.CheckConstraint("state IN ('queued', 'running', 'done', 'failed', 'cancelled')", name=op.f("ck_jobs_state")),
        sa.PrimaryKeyConstraint("job_id", name=op.f("pk_jobs")),
    )
    op.create_index(op.f("ix_jobs_kind"), "jobs", ["kind"])
    op.create_index(op.f("ix_jobs_state"), "jobs", ["state"])

    op.create_table(
        "models",
        sa.Column("version", sa.String(length=64), nullable=False),
        sa.Column("scope", sa.String(length=32), nullable=False),
        sa.Column("metrics", sa.Text(), nullable=False),
        _id("weights_sha256"),
        sa.Column("weights_file", sa.String(length=512), nullable=True),
        sa.Column("data_summary", sa.Text(), nullable=False),
        sa.Column("active", sa.Boolean(), nullable=False),
        _created(),
        sa.PrimaryKeyConstraint("version", name=op.f("pk_models")),
    )
    op.create_index(op.f("ix_models_active"), "models", ["active"])
    op.create_index(op.f("ix_models_scope"), "models", ["scope"])

    op.create_table(
        "datasets",
        sa.Column("dataset_id", sa.String(length=64), nullable=False),
        sa.Column("name", sa.String(length=128), nullable=False),
        sa.Column("filters", sa.Text(), nullable=False),
        _created(),
        sa.PrimaryKeyConstraint("dataset_id", name=op.f("pk_datasets")),
    )
    op.create_index(op.f("ix_datasets_name"), "datasets", ["name"])

    op.create_table(
        "splits",
        sa.Column("dataset_id", sa.String(length=64), nullable=False),
        _id("configuration_id"),
        sa.Column("split", sa.String(length=5), nullable=False),
        sa.CheckConstraint("split IN ('train', 'val', 'test')", name=op.f("ck_splits_split")),
        sa.ForeignKeyConstraint(
            ["configuration_id"],
            ["configurations.configuration_id"],
            name=op.f("fk_splits_configuration_id_configurations"),
        ),
        sa.ForeignKeyConstraint(["dataset_id"], ["datasets.dataset_id"], name=op.f("fk_splits_dataset_id_datasets")),
        sa.PrimaryKeyConstraint("dataset_id", "configuration_id", name=op.f("pk_splits")),
    )


def downgrade() -> None:
    for table in ("splits", "datasets", "models", "jobs", "plans", "files", "configurations"):
        op.drop_table(table)
