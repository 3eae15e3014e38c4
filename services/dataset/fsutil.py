"""Durable file operations: fsync'd writes, atomic renames, digests."""

from __future__ import annotations

import hashlib
import os
import secrets
from pathlib import Path

CHUNK = 1 << 20
TMP_SUFFIX = ".tmp"
"""Suffix of every temporary file; a leftover one is swept by verify."""


def fsync_dir(path: Path) -> None:
    """Make a folder's entries (a rename, a new file) durable."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def ensure_dir(path: Path) -> None:
    """Create ``path`` and its missing parents, fsyncing each parent that gained an entry."""
    missing: list[Path] = []
    p = path
    while not p.exists():
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            continue
        fsync_dir(d.parent)


def tmp_path(final: Path) -> Path:
    """A temporary name next to ``final``, unique per writer: ``<name>.<pid>.<random>.tmp``."""
    return final.with_name(f"{final.name}.{os.getpid()}.{secrets.token_hex(4)}{TMP_SUFFIX}")


def publish(tmp: Path, final: Path) -> None:
    """Rename a written, fsync'd temporary file to its final name and make the rename durable."""
    os.replace(tmp, final)
    fsync_dir(final.parent)


def write_durable(final: Path, data: bytes) -> None:
    """Write ``data`` to ``final`` atomically: temporary file, fsync, rename, fsync of the folder."""
    ensure_dir(final.parent)
    tmp = tmp_path(final)
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        publish(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(CHUNK):
            h.update(chunk)
    return h.hexdigest()
