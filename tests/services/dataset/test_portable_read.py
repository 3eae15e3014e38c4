"""The trajectory files are plain Parquet: pyarrow, pandas and DuckDB read them with no retamp code."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from retamp.settings import Settings
from services.dataset import DatasetStore
from services.dataset.layout import resolve
from tests.services.dataset import factory as f

READER = r"""
import json, sys
import duckdb
import pandas as pd
import pyarrow.parquet as pq

path, plan_id = sys.argv[1], sys.argv[2]
out = {}

pf = pq.ParquetFile(path)
meta = json.loads(pf.schema_arrow.metadata[b"retamp"])
entry = next(p for p in meta["plans"] if p["plan_id"] == plan_id)
rg = pf.read_row_group(entry["row_group"])
out["pyarrow"] = {
    "row_groups": pf.num_row_groups,
    "steps": rg.num_rows,
    "robot_ids": entry["robot_ids"],
    "q_last": rg.column("q")[rg.num_rows - 1].as_py(),
    "compression": pf.metadata.row_group(0).column(0).compression,
}

df = pd.read_parquet(path)
mine = df[df["plan_id"] == plan_id].sort_values("step")
out["pandas"] = {"rows": len(df), "steps": len(mine), "held": [list(map(int, h)) for h in mine["held"]]}

con = duckdb.connect()
rows = con.execute(
    "SELECT step, q, objects FROM read_parquet(?) WHERE plan_id = ? ORDER BY step", [path, plan_id]
).fetchall()
kv = con.execute("SELECT value FROM parquet_kv_metadata(?) WHERE key = 'retamp'", [path]).fetchone()[0]
out["duckdb"] = {
    "steps": len(rows),
    "q_first": list(rows[0][1]),
    "objects_first": list(rows[0][2]),
    "plans_in_footer": len(json.loads(kv)["plans"]),
}
out["retamp_imported"] = sorted(m for m in sys.modules if m.split(".")[0] in ("retamp", "services", "schemas"))
print(json.dumps(out))
"""


def test_files_are_read_by_pyarrow_pandas_and_duckdb_alone(tmp_path: Path) -> None:
    with DatasetStore(Settings(data=tmp_path / "data", database_url=None)) as store:
        cfg = f.config(f.scene("conveyor", 2, 2))
        entries = [f.entry(cfg, 0, makespan=9), f.entry(cfg, 1, makespan=4)]
        record = store.write_unit([cfg], entries)
        assert record is not None
        path = resolve(store.root, record.file)
    target = entries[1]
    assert target.trajectory is not None
    done = subprocess.run(
        [sys.executable, "-I", "-c", READER, str(path), target.record.plan_id],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    traj = target.trajectory
    assert out["retamp_imported"] == []
    assert out["pyarrow"]["row_groups"] == 2 and out["pyarrow"]["steps"] == 5
    assert out["pyarrow"]["robot_ids"] == ["r0", "r1"] and out["pyarrow"]["compression"] == "ZSTD"
    assert np.array_equal(np.array(out["pyarrow"]["q_last"]).reshape(2, 6), traj.q[-1])
    assert out["pandas"]["rows"] == 10 + 5 and out["pandas"]["steps"] == 5
    assert np.array_equal(np.array(out["pandas"]["held"]), traj.held)
    assert out["duckdb"]["steps"] == 5 and out["duckdb"]["plans_in_footer"] == 2
    assert np.array_equal(np.array(out["duckdb"]["q_first"]).reshape(2, 6), traj.q[0])
    assert np.array_equal(np.array(out["duckdb"]["objects_first"]).reshape(2, 7), traj.objects[0])
