"""The model registry: weights under ``{data}/models/``, one row per model in the index, one active per scope.

Weights are written atomically (temporary file, fsync, rename, fsync of the folder) before the row that
names them commits, with their sha256 in the row; a model is loaded only when the file's digest matches.
Activation is one UPDATE over every model of the scope (``active = version == V``) in one transaction, so
readers see the old or the new active model, never none or two.
"""

from __future__ import annotations

import hashlib
import io
import json
import secrets
from datetime import UTC, datetime
from pathlib import Path, PurePosixPath
from typing import Any

import torch
from sqlalchemy import func, select, update

from schemas.records import ModelRecord, PlanRecord
from services.dataset.fsutil import sha256_file, write_durable
from services.dataset.store import DatasetStore
from services.dataset.tables import table_of
from services.learning.errors import ModelIntegrityError, ModelNotFoundError, NoActiveModelError
from services.learning.jsonable import json_safe
from services.learning.model import Architecture, MakespanModel, build_net
from services.learning.scopes import check_scope, families_of

MODELS_DIR = "models"
WEIGHTS_SUFFIX = ".pt"

models = table_of(ModelRecord)
plans = table_of(PlanRecord)


def new_version(scope: str, now: datetime | None = None) -> str:
    """``{scope}-{UTC time}-{random}``: sortable by creation, unique across concurrent trainers."""
    stamp = (now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%SZ")
    return f"{scope}-{stamp}-{secrets.token_hex(4)}"


def weights_path(root: Path, rel: str) -> Path:
    p = PurePosixPath(rel)
    if p.is_absolute() or ".." in p.parts or not p.parts or p.parts[0] != MODELS_DIR:
        raise ModelIntegrityError(f"weights path {rel!r} is not a relative path under {MODELS_DIR}/")
    return root.joinpath(*p.parts)


def count_plans_of(store: DatasetStore, scope: str) -> int:
    """Successful plans with a makespan of the scope's families in the index (what training would see)."""
    stmt = (
        select(func.count())
        .select_from(plans)
        .where(plans.c.status == "success", plans.c.makespan.is_not(None), plans.c.family.in_(families_of(scope)))
    )
    return int(store.index.scalar(stmt))


def register(
    store: DatasetStore,
    net: MakespanModel,
    scope: str,
    *,
    objective: str,
    metrics: dict[str, Any],
    data_summary: dict[str, Any],
    plans_seen: int,
    activate: bool = True,
    version: str | None = None,
) -> ModelRecord:
    """Store ``net``'s weights and its row; make it the scope's active model when ``activate``."""
    check_scope(scope)
    version = version or new_version(scope)
    buf = io.BytesIO()
    torch.save(net.state_dict(), buf)
    data = buf.getvalue()
    rel = str(PurePosixPath(MODELS_DIR, scope, version + WEIGHTS_SUFFIX))
    path = weights_path(store.root, rel)
    write_durable(path, data)
    record = ModelRecord(
        version=version,
        scope=scope,
        metrics=json.dumps(json_safe(metrics)),
        weights_sha256=sha256_file(path),
        weights_file=rel,
        data_summary=json.dumps(json_safe(data_summary)),
        objective=objective,  # type: ignore[arg-type]
        architecture=json.dumps(net.arch.to_dict()),
        plans_seen=plans_seen,
    )
    with store.index.transaction() as conn:
        store.index.insert_ignore(conn, [record])
        if activate:
            conn.execute(update(models).where(models.c.scope == scope).values(active=models.c.version == version))
    return get(store, version)


def activate(store: DatasetStore, version: str) -> ModelRecord:
    """Make ``version`` its scope's only active model (one statement, one transaction)."""
    record = get(store, version)
    with store.index.transaction() as conn:
        conn.execute(update(models).where(models.c.scope == record.scope).values(active=models.c.version == version))
    return get(store, version)


def get(store: DatasetStore, version: str) -> ModelRecord:
    record = store.index.get(ModelRecord, version)
    if record is None:
        raise ModelNotFoundError(version)
    return record


def active(store: DatasetStore, scope: str) -> ModelRecord:
    check_scope(scope)
    rows = store.index.fetch(ModelRecord, select(models).where(models.c.scope == scope, models.c.active.is_(True)))
    if not rows:
        raise NoActiveModelError(scope)
    return rows[0]


def active_version(store: DatasetStore, scope: str) -> str:
    """The version of the active model of ``scope`` (one small query: what a ranker asks on every request)."""
    check_scope(scope)
    version = store.index.scalar(select(models.c.version).where(models.c.scope == scope, models.c.active.is_(True)))
    if version is None:
        raise NoActiveModelError(scope)
    return str(version)


def latest(store: DatasetStore, scope: str) -> ModelRecord | None:
    """The most recently created model of ``scope``, active or not."""
    check_scope(scope)
    stmt = select(models).where(models.c.scope == scope).order_by(models.c.created.desc(), models.c.version.desc())
    rows = store.index.fetch(ModelRecord, stmt.limit(1))
    return rows[0] if rows else None


def list_models(store: DatasetStore, scope: str | None = None, limit: int = 100, offset: int = 0) -> list[ModelRecord]:
    """Models, newest first."""
    stmt = select(models)
    if scope is not None:
        stmt = stmt.where(models.c.scope == check_scope(scope))
    stmt = stmt.order_by(models.c.created.desc(), models.c.version.desc()).limit(limit).offset(offset)
    return store.index.fetch(ModelRecord, stmt)


def load(store: DatasetStore, record: ModelRecord) -> MakespanModel:
    """The network of ``record``, only when its weights file's sha256 matches the registry."""
    if record.weights_file is None:
        raise ModelIntegrityError(f"model {record.version} has no weights file")
    path = weights_path(store.root, record.weights_file)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelIntegrityError(
            f"model {record.version}: cannot read {record.weights_file}: {exc.strerror}"
        ) from None
    digest = hashlib.sha256(data).hexdigest()
    if digest != record.weights_sha256:
        raise ModelIntegrityError(
            f"model {record.version}: {record.weights_file} has sha256 {digest}, the registry says "
            f"{record.weights_sha256}; refusing to load it"
        )
    state = torch.load(io.BytesIO(data), weights_only=True)
    net = build_net(Architecture.from_dict(json.loads(record.architecture)))
    net.load_state_dict(state)
    net.eval()
    return net
