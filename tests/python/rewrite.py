"""Rewrite a cg run folder's tables as other tools write Parquet.

Usage: python3 rewrite.py RUN OUT [TOOLS]

For every tool (pyarrow, polars, duckdb; TOOLS is a comma-separated subset)
and every compression it offers, and for pyarrow with dictionary encoding
on and off, writes OUT/<tool>-<codec>[-<encoding>]/ holding run.parquet,
contacts.parquet and series.parquet as single files (not folders of parts),
with the columns in reverse order and one extra column, as another tool's
pipeline would leave them. Two more pyarrow folders: one with every
table's rows sorted by particle (snapshots interleaved), one with each
table a folder of parts as pyarrow's dataset writer names them. pyarrow
keeps the tables' key-value metadata; polars and DuckDB drop it, as they
do. Prints the folders written, one a line.
"""

import os
import sys

import pyarrow as pa
import pyarrow.parquet as pq

CODECS = ["snappy", "zstd", "gzip", "lz4", "brotli", "none"]


def shuffled(table):
    """Columns reversed, plus one the readers must ignore."""
    t = table.select(list(reversed(table.column_names)))
    extra = pa.array([0.5] * t.num_rows, pa.float64())
    return t.append_column("written_by_another_tool", extra)


def main():
    run, out = sys.argv[1], sys.argv[2]
    tools = sys.argv[3].split(",") if len(sys.argv) > 3 else ["pyarrow", "polars", "duckdb"]
    tables = {
        name: shuffled(pq.read_table(os.path.join(run, name)))
        for name in ["run.parquet", "contacts.parquet", "series.parquet"]
    }
    written = []

    def folder(label):
        d = os.path.join(out, label)
        os.makedirs(d, exist_ok=True)
        written.append(d)
        return d

    if "pyarrow" in tools:
        for codec in CODECS:
            for dictionary in [True, False]:
                d = folder(f"pyarrow-{codec}-{'dictionary' if dictionary else 'plain'}")
                for name, t in tables.items():
                    pq.write_table(
                        t,
                        os.path.join(d, name),
                        compression=codec,
                        use_dictionary=dictionary,
                    )
        d = folder("pyarrow-snappy-by-particle")
        for name, t in tables.items():
            key = "id" if "id" in t.column_names else ("i" if "i" in t.column_names else "step")
            pq.write_table(t.sort_by([(key, "ascending")]), os.path.join(d, name))
        import pyarrow.dataset as ds

        d = folder("pyarrow-dataset")
        for name, t in tables.items():
            rows = max(1, t.num_rows // 3 + 1)
            ds.write_dataset(
                t,
                os.path.join(d, name),
                format="parquet",
                max_rows_per_file=rows,
                max_rows_per_group=rows,
            )
    if "polars" in tools:
        import polars as pl

        # polars' codecs ("uncompressed" is its name for none)
        for codec in ["snappy", "zstd", "gzip", "lz4", "brotli", "uncompressed"]:
            d = folder(f"polars-{codec}")
            for name, t in tables.items():
                pl.from_arrow(t).write_parquet(os.path.join(d, name), compression=codec)
    if "duckdb" in tools:
        import duckdb

        con = duckdb.connect()
        for codec in ["snappy", "zstd", "gzip", "lz4", "brotli", "uncompressed"]:
            d = folder(f"duckdb-{codec}")
            for name, t in tables.items():
                con.register("t", t)
                path = os.path.join(d, name).replace("'", "''")
                con.execute(f"COPY t TO '{path}' (FORMAT PARQUET, COMPRESSION '{codec}')")
                con.unregister("t")
    for d in written:
        print(d)


if __name__ == "__main__":
    main()
