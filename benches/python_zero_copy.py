"""What cgkit's zero-copy hand-over costs against a Parquet read of the same
table: a particle snapshot of 1e6 particles (docs/benchmarks.md, "The
Python module").

Usage: python3 benches/python_zero_copy.py RUN [N]

RUN is any run folder (its particle table's schema and metadata are
reused); a copy with one synthetic snapshot of N particles (default 1e6),
and without the checkpoint (whose part checksums it no longer matches), is
written to a temporary folder. Times, best of five, each:
- `Run.particles()` of `cgkit.open(copy)`: our Rust Parquet reader, then
  the batches handed to pyarrow through the Arrow C data interface (a
  module built with the release profile, as `pip install ./crates/python`
  builds it: the dev profile leaves the Parquet crate unoptimised);
- `pyarrow.parquet.read_table` of the same file, on its threads and on one
  (our reader decodes on one);
- `polars.from_arrow` of the cgkit table (zero-copy too);
and pyarrow's memory pool before and after each: buffers handed over by
Rust are not pyarrow's, so a zero-copy hand-over allocates nothing there.
"""
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import cgkit


def best(f, rounds=5):
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    run = Path(sys.argv[1])
    n = int(float(sys.argv[2])) if len(sys.argv) > 2 else 1_000_000
    part = sorted((run / "run.parquet").iterdir())[0]
    schema = pq.read_schema(part)
    rng = np.random.default_rng(1)
    cols = {}
    for field in schema:
        if pa.types.is_floating(field.type):
            cols[field.name] = pa.array(rng.random(n), field.type)
        else:
            cols[field.name] = pa.array(np.arange(n) if field.name == "id" else np.zeros(n, dtype=np.int64),
                                        field.type)
    table = pa.table(cols, schema=schema)
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "run"
        shutil.copytree(run, copy)
        # the checkpoint records the checksums of the parts it wrote: this
        # part is another, so the copy is a folder of tables without one
        (copy / "checkpoint.bin").unlink()
        shutil.rmtree(copy / "run.parquet")
        (copy / "run.parquet").mkdir()
        pq.write_table(table, copy / "run.parquet" / part.name)
        size = (copy / "run.parquet" / part.name).stat().st_size
        before = pa.total_allocated_bytes()
        run_copy = cgkit.open(copy)
        t_ours, ours = best(run_copy.particles)
        ours_pool = pa.total_allocated_bytes() - before
        del ours
        before = pa.total_allocated_bytes()
        t_pa, theirs = best(lambda: pq.read_table(copy / "run.parquet"))
        pa_pool = pa.total_allocated_bytes() - before
        t_pa1, _ = best(lambda: pq.read_table(copy / "run.parquet", use_threads=False))
        ours = run_copy.particles()
        assert ours.replace_schema_metadata(None).equals(theirs.replace_schema_metadata(None))
        try:
            import polars as pl

            t_pl, _ = best(lambda: pl.from_arrow(ours))
        except ImportError:
            t_pl = float("nan")
    print(f"{n} particles, {len(schema)} columns, file {size / 1e6:.1f} MB")
    print(f"cgkit Run.particles()        {1e3 * t_ours:8.1f} ms   pyarrow pool +{ours_pool / 1e6:.1f} MB")
    print(f"pyarrow.parquet.read_table   {1e3 * t_pa:8.1f} ms   pyarrow pool +{pa_pool / 1e6:.1f} MB")
    print(f"  the same, one thread        {1e3 * t_pa1:8.1f} ms")
    print(f"polars.from_arrow(cgkit's)   {1e3 * t_pl:8.2f} ms")


if __name__ == "__main__":
    main()
