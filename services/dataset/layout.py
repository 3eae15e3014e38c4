"""The on-disk layout of a data folder, fixed in named constants and versioned.

```
{data}/layout.json                                   {"layout_version": 1}
{data}/index.sqlite                                  the default SQL index (SQLite, WAL)
{data}/trajectories/{family}/{unit[:2]}/{unit}.parquet   one closed file per unit of work
```

``unit`` is the sha256 of the sorted plan ids the file holds, so writing the same unit again yields the
same name. A file holds one row per time step and one row group per plan, in the order of the
``retamp`` key of its footer metadata; the index's ``plans.row_group`` is that row group's number.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from pathlib import Path, PurePosixPath

from services.dataset.errors import DatasetError, LayoutVersionError
from services.dataset.fsutil import TMP_SUFFIX as TMP_SUFFIX
from services.dataset.fsutil import ensure_dir, write_durable

LAYOUT_VERSION = 1
LAYOUT_FILE = "layout.json"
INDEX_FILE = "index.sqlite"
TRAJECTORY_DIR = "trajectories"
TRAJECTORY_SUFFIX = ".parquet"
MIXED_FAMILY = "mixed"
PARQUET_COMPRESSION = "zstd"
PARQUET_META_KEY = b"retamp"
"""Footer key-value metadata key: JSON with the layout version and, per plan, its row group and ids."""


def unit_name(plan_ids: Iterable[str]) -> str:
    """The stable name of a unit: sha256 of its sorted plan ids."""
    return hashlib.sha256("\n".join(sorted(plan_ids)).encode()).hexdigest()


def unit_file(families: Iterable[str], plan_ids: Iterable[str]) -> str:
    """The data-root-relative POSIX path of the file holding ``plan_ids``."""
    fams = set(families)
    family = fams.pop() if len(fams) == 1 else MIXED_FAMILY
    unit = unit_name(plan_ids)
    return str(PurePosixPath(TRAJECTORY_DIR, family, unit[:2], unit + TRAJECTORY_SUFFIX))


def resolve(root: Path, rel: str) -> Path:
    """The absolute path of an indexed file; paths that leave the data root are refused."""
    p = PurePosixPath(rel)
    if p.is_absolute() or ".." in p.parts or not p.parts or p.parts[0] != TRAJECTORY_DIR:
        raise DatasetError(f"indexed path {rel!r} is not a relative path under {TRAJECTORY_DIR}/")
    return root.joinpath(*p.parts)


def relative(root: Path, path: Path) -> str:
    return path.relative_to(root).as_posix()


def check_version(version: object, where: str) -> None:
    if version != LAYOUT_VERSION:
        raise LayoutVersionError(
            f"{where} has layout version {version!r}; this retamp reads layout version {LAYOUT_VERSION} only "
            "(use a retamp of that version, or a fresh data folder)"
        )


def open_layout(root: Path) -> None:
    """Check the data folder's layout version, writing ``layout.json`` into a folder that has none."""
    ensure_dir(root)
    marker = root / LAYOUT_FILE
    if not marker.exists():
        write_durable(marker, json.dumps({"layout_version": LAYOUT_VERSION}).encode())
        return
    try:
        version = json.loads(marker.read_text()).get("layout_version")
    except (json.JSONDecodeError, AttributeError) as exc:
        raise LayoutVersionError(f"{marker} is not a layout file ({exc}); expected {{\"layout_version\": 1}}") from None
    check_version(version, f"data folder {root}")
