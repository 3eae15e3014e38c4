"""Models: the training objective, the network's architecture and the plans the model saw.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-16

``plans_seen`` lets the training worker count the plans added since the last model of a scope; the
architecture is needed to rebuild a network before its weights are loaded.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("models", recreate="always") as batch:
        batch.add_column(sa.Column("objective", sa.String(length=8), nullable=False, server_default="mse"))
        batch.add_column(sa.Column("architecture", sa.Text(), nullable=False, server_default="{}"))
        batch.add_column(sa.Column("plans_seen", sa.BigInteger(), nullable=False, server_default="0"))
        batch.create_check_constraint("objective", "objective IN ('mse', 'pairwise')")


def downgrade() -> None:
    with op.batch_alter_table("models", recreate="always") as batch:
        batch.drop_constraint("objective", type_="check")
        batch.drop_column("plans_seen")
        batch.drop_column("architecture")
        batch.drop_column("objective")
