"""Turn the first snapshot of a cg run into a LAMMPS data file.

Usage: python3 to_data.py RUN_DIR OUT.data [centre|lower RATE]

Positions, diameters, density and lab-frame velocities of the snapshot at
step 0 (the prepared packing, velocities on the linear profile), in the same
scaled units (LAMMPS `units si` is only a label here: every number is passed
through unchanged). The velocities are cg's, the box centre at rest; with
`lower RATE` they are shifted by RATE * ly / 2 in x, to the frame LAMMPS's
`compute temp/deform` assumes (the lower boundary at rest).
"""
import json
import math
import sys

import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq

run, out = sys.argv[1], sys.argv[2]
df = pl.read_parquet(f"{run}/run.parquet")
df = df.filter(pl.col("step") == df["step"].min()).sort("id")
meta = pq.read_metadata(ds.dataset(f"{run}/run.parquet", format="parquet").files[0]).metadata
cfg = json.loads(meta[b"cg.config"])
rho = cfg["system"]["density"]
lx, ly, lz = df["box_x"][0], df["box_y"][0], df["box_z"][0]
shift = 0.5 * float(sys.argv[4]) * ly if len(sys.argv) > 4 and sys.argv[3] == "lower" else 0.0
with open(out, "w") as f:
    f.write("cg snapshot at step 0\n\n")
    f.write(f"{df.height} atoms\n1 atom types\n\n")
    f.write(f"0 {lx!r} xlo xhi\n0 {ly!r} ylo yhi\n0 {lz!r} zlo zhi\n0.0 0.0 0.0 xy xz yz\n\n")
    f.write("Atoms # sphere\n\n")
    for k, row in enumerate(df.iter_rows(named=True)):
        f.write(f"{k + 1} 1 {2 * row['radius']!r} {rho!r} {row['x']!r} {row['y']!r} {row['z']!r}\n")
    f.write("\nVelocities\n\n")
    for k, row in enumerate(df.iter_rows(named=True)):
        f.write(f"{k + 1} {row['vx'] + shift!r} {row['vy']!r} {row['vz']!r} 0 0 0\n")
