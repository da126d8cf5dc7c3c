"""Open a cg run folder the way a notebook user would and check the schema.

Usage: python3 tests/python/check_run.py RUN_DIR

Checks, with pyarrow and polars (and DuckDB when installed), that the three
tables open by their folder names, hold the documented columns with the
documented types, carry the run configuration and units in their metadata,
and agree with each other (same steps in particles and contacts, p equal to
the trace of the stress over three).
"""
import json
import sys

import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq

run = sys.argv[1]

PARTICLES = {
    "step": pl.Int64, "time": pl.Float64, "strain": pl.Float64, "id": pl.UInt32,
    "radius": pl.Float64, "x": pl.Float64, "y": pl.Float64, "z": pl.Float64,
    "vx": pl.Float64, "vy": pl.Float64, "vz": pl.Float64, "box_x": pl.Float64,
    "box_y": pl.Float64, "box_z": pl.Float64, "le_offset": pl.Float64,
    "shear_rate": pl.Float64,
}
CONTACTS = {
    "step": pl.Int64, "time": pl.Float64, "strain": pl.Float64, "i": pl.UInt32,
    "j": pl.UInt32, "fx": pl.Float64, "fy": pl.Float64, "fz": pl.Float64,
    "bx": pl.Float64, "by": pl.Float64, "bz": pl.Float64, "overlap": pl.Float64,
}
SERIES = {"step": pl.Int64}
for name in ["time", "strain", "p", "tau", "temperature", "coordination",
             "kinetic_energy", "elastic_energy", "max_overlap", "shear_work",
             "contact_dissipation", "drag_dissipation"]:
    SERIES[name] = pl.Float64
for suffix in ["", "_kin", "_con"]:
    for t in ["xx", "yy", "zz", "xy", "xz", "yz"]:
        SERIES[f"s{t}{suffix}"] = pl.Float64


def check(table, expected):
    path = f"{run}/{table}"
    df = pl.read_parquet(path)
    for col, dtype in expected.items():
        assert col in df.columns, f"{table}: missing column {col}"
        assert df.schema[col] == dtype, f"{table}: {col} is {df.schema[col]}, expected {dtype}"
    t = pq.read_table(path)
    assert t.num_rows == df.height, f"{table}: pyarrow and polars disagree on rows"
    part = ds.dataset(path, format="parquet").files[0]
    meta = pq.read_metadata(part).metadata
    config = json.loads(meta[b"cg.config"])
    units = json.loads(meta[b"cg.units"])
    assert config["system"]["n"] > 0 and "shear" in config
    assert units["p"].startswith("m_u/(x_u t_u^2)")
    return df


particles = check("run.parquet", PARTICLES)
contacts = check("contacts.parquet", CONTACTS)
series = check("series.parquet", SERIES)

n = particles.group_by("step").len()["len"].unique().to_list()
assert len(n) == 1, f"snapshots of different sizes: {n}"
assert set(contacts["step"].unique().to_list()) <= set(particles["step"].unique().to_list())
trace = (series["sxx"] + series["syy"] + series["szz"]) / 3
assert ((series["p"] - trace).abs() <= 1e-9 * series["p"].abs().clip(lower_bound=1.0)).all()
assert ((series["tau"] + series["sxy"]).abs() <= 1e-12 * series["tau"].abs().clip(lower_bound=1.0)).all()
assert particles["y"].min() >= 0 and (particles["y"] < particles["box_y"]).all()

try:
    import duckdb
    rows = duckdb.sql(f"select count(*) from '{run}/run.parquet/*.parquet'").fetchall()[0][0]
    assert rows == particles.height
except ImportError:
    pass

print(f"ok: {particles.height} particle rows, {contacts.height} contact rows, {series.height} series rows")
