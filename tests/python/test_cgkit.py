"""The cgkit Python module against the cg command line on the same runs.

Every function of the module calls the library function the CLI calls,
so its results must equal the CLI's exactly (same code path, same
floating-point operations): the comparisons below are equalities, not
tolerances, except where a value crosses a text format (JSON) and back.

Run by tests/run after the module is built and installed:
    python3 -m pytest tests/python/test_cgkit.py
The cg binary is $CG_BIN (default target/debug/cg).
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import cgkit

ROOT = Path(__file__).resolve().parents[2]
CG = os.environ.get("CG_BIN", str(ROOT / "target" / "debug" / "cg"))

# the paper's Table 1 system, small and short: 300 particles, 2 strain
# units at rate 0.01, a snapshot every 0.5
CONFIG = """
[system]
n = 300
phi = 0.6
seed = 2
[shear]
rate = 0.01
strain = 2.0
[output]
snapshot_every = 0.5
"""


def cg(*args, check=True):
    out = subprocess.run([CG, *map(str, args)], capture_output=True, text=True)
    if check and out.returncode != 0:
        raise AssertionError(f"cg {' '.join(map(str, args))} failed:\n{out.stderr}")
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs")
    config = d / "config.toml"
    config.write_text(CONFIG)
    cg("run", "--config", config, "--out", d / "a")
    return d / "a"


def without_metadata(t: pa.Table) -> pa.Table:
    return t.replace_schema_metadata(None)


def test_tables_are_the_files(run_dir):
    r = cgkit.open(run_dir)
    for which, file in [("particles", "run.parquet"), ("contacts", "contacts.parquet"), ("series", "series.parquet")]:
        ours = r.table(which)
        theirs = pq.read_table(run_dir / file)
        assert ours.num_rows == theirs.num_rows > 0, which
        assert without_metadata(ours).equals(without_metadata(theirs)), which
        assert b"cg.config" in ours.schema.metadata, which
    # the parameters are the ones the run resolved (run.toml), as cg.config
    meta = pq.read_schema(next((run_dir / "run.parquet").iterdir())).metadata
    assert r.params == json.loads(meta[b"cg.config"])
    assert r.params["system"]["n"] == 300
    assert r.series().column("strain").to_numpy()[-1] == pytest.approx(2.0, abs=0.011)


def test_polars_reads_the_tables_without_copying_them_through_a_file(run_dir):
    pl = pytest.importorskip("polars")
    r = cgkit.open(run_dir)
    df = r.to_polars("particles")
    assert isinstance(df, pl.DataFrame)
    assert df.height == r.particles().num_rows


def test_analyse_is_cg_analyse(run_dir):
    cli = json.loads(cg("analyse", "--json", run_dir).stdout)
    assert cgkit.analyse(run_dir) == cli
    cli = json.loads(cg("analyse", "--json", "--no-structure", "--from-strain", "0.5", run_dir).stdout)
    assert cgkit.analyse(run_dir, from_strain=0.5, structure=False) == cli


def test_layers_is_cg_layers(run_dir):
    cli = json.loads(cg("layers", "--json", run_dir).stdout)
    ours = cgkit.layers(run_dir)
    ours.pop("note", None)
    assert ours == cli


def test_profile_is_cg_profile(run_dir, tmp_path):
    out = tmp_path / "p.parquet"
    cg("profile", run_dir, "--out", out, "--points", "40", "--kernel", "gauss", "--from-strain", "1")
    ours = cgkit.profile(run_dir, points=40, kernel="gauss", from_strain=1.0)
    assert without_metadata(ours).equals(without_metadata(pq.read_table(out)))
    # the fields in time too
    cg("profile", run_dir, "--out", tmp_path / "t.parquet", "--points", "20", "--every", "0.5")
    ours = cgkit.profile(run_dir, points=20, every=0.5)
    assert len(set(ours.column("window").to_pylist())) == 5
    theirs = pq.read_table(tmp_path / "t.parquet")
    assert ours.schema.names == theirs.schema.names and ours.num_rows == theirs.num_rows
    # column by column: a window's bins without contacts hold NaN fabrics,
    # which Table.equals counts as different from themselves
    for name in theirs.schema.names:
        np.testing.assert_array_equal(ours.column(name).to_numpy(), theirs.column(name).to_numpy(), err_msg=name)


def snapshot_strain(run_dir, near):
    """The strain of the run's snapshot nearest `near` (a snapshot falls on
    a whole step, not on the exact strain asked for)."""
    strains = np.unique(pq.read_table(run_dir / "run.parquet").column("strain").to_numpy())
    return float(strains[np.argmin(abs(strains - near))])


def frame(run_dir, near):
    """The snapshot of the run nearest strain `near` as plain arrays, rows by id."""
    strain = snapshot_strain(run_dir, near)
    p = pq.read_table(run_dir / "run.parquet")
    p = p.filter(p.column("strain").to_numpy() == strain)
    p = p.take(np.argsort(p.column("id").to_numpy()))
    c = pq.read_table(run_dir / "contacts.parquet")
    c = c.filter(c.column("step").to_numpy() == p.column("step")[0].as_py())
    col = lambda t, *names: np.column_stack([t.column(n).to_numpy() for n in names])
    return dict(
        positions=col(p, "x", "y", "z"),
        velocities=col(p, "vx", "vy", "vz"),
        radii=p.column("radius").to_numpy().copy(),
        box=col(p, "box_x", "box_y", "box_z")[0],
        offset=p.column("le_offset")[0].as_py(),
        shear_rate=p.column("shear_rate")[0].as_py(),
        # ids are 0..n, so an id is its row once sorted
        contacts=col(c, "i", "j").astype(np.int64),
        forces=col(c, "fx", "fy", "fz"),
        branches=col(c, "bx", "by", "bz"),
    )


def coarse_grain_against_cg_profile(run_dir, tmp_path, **drop):
    strain = snapshot_strain(run_dir, 1.5)
    out = tmp_path / "one.parquet"
    # the window holds that one snapshot (they are 0.5 apart)
    cg("profile", run_dir, "--out", out, "--points", "30", "--from-strain", strain - 1e-3, "--to-strain", strain + 1e-3)
    theirs = pq.read_table(out)
    params = cgkit.open(run_dir).params
    f = frame(run_dir, 1.5)
    for k in drop:
        f.pop(k)
    ours = cgkit.coarse_grain(
        **f,
        density=params["system"]["density"],
        stiffness=params["contact"]["stiffness"],
        # the run's nominal mean diameter, as cg profile takes it
        diameter=params["system"]["mean_diameter"],
        points=30,
    )
    # the window's strains say where the frame came from; the rest are fields
    fields = [n for n in theirs.schema.names if n not in ("window", "strain_from", "strain_to", "snapshots")]
    assert len(fields) > 20
    return [(name, ours.column(name).to_numpy(), theirs.column(name).to_numpy()) for name in fields]


def test_coarse_grain_of_arrays_is_cg_profile_of_the_frame(run_dir, tmp_path):
    """Given the frame's branch vectors, the same numbers to the last bit."""
    for name, a, b in coarse_grain_against_cg_profile(run_dir, tmp_path):
        np.testing.assert_array_equal(a, b, err_msg=name)


def test_coarse_grain_takes_the_branch_vectors_across_the_sheared_boundary(run_dir, tmp_path):
    """Without them, the module takes each pair's minimum image in the
    sheared box, as the engine did: the same vectors up to the round-off of
    their subtraction, so the fields agree to 1e-12 of their largest value
    (a pair taken across the wrong image would move a bin's stress by a
    whole contact's share, far above that)."""
    for name, a, b in coarse_grain_against_cg_profile(run_dir, tmp_path, branches=True):
        scale = np.nanmax(np.abs(b)) if np.isfinite(b).any() else 1.0
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(scale, 1e-300), err_msg=name)


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda f: f.update(positions=f["positions"][:, :2]), "positions: shape"),
        (lambda f: f["positions"].__setitem__((3, 1), np.nan), "positions: row 3"),
        (lambda f: f["radii"].__setitem__(5, -1.0), "radii: row 5"),
        (lambda f: f.update(radii=f["radii"][:-1]), "radii:"),
        (lambda f: f["positions"].__setitem__((7, 0), f["box"][0] + 1.0), "outside the box"),
        (lambda f: f.update(box=np.array([1.0, -2.0, 3.0])), "box:"),
        (lambda f: f.update(forces=None), "contacts and forces"),
        (lambda f: f["contacts"].__setitem__((0, 1), 10**6), "contacts: row 0"),
        (lambda f: f.update(velocities=f["velocities"][:-2]), "velocities: shape"),
        (lambda f: f.update(offset=1e9), "offset:"),
        (lambda f: f.update(branches=f["branches"][:3]), "branches: shape"),
    ],
)
def test_bad_arrays_raise_naming_the_argument(run_dir, change, needle):
    f = frame(run_dir, 1.0)
    change(f)
    with pytest.raises(ValueError, match=needle.replace("(", r"\(")):
        cgkit.coarse_grain(**f, density=2000.0)


def test_requests_past_the_machine_are_refused_before_any_work(run_dir):
    """A bin count whose profiles would not fit in memory is refused with
    the numbers, not attempted (the kernel would kill the interpreter)."""
    f = frame(run_dir, 1.0)
    with pytest.raises(cgkit.CgError, match="points.*GB"):
        cgkit.coarse_grain(**f, density=2000.0, points=10**12)
    with pytest.raises(cgkit.CgError, match="points.*GB"):
        cgkit.profile(run_dir, points=10**12)


def test_library_errors_are_cg_errors(tmp_path):
    with pytest.raises(cgkit.CgError, match="does not exist"):
        cgkit.open(tmp_path / "nothing")
    (tmp_path / "foreign.parquet").write_bytes(b"PAR1 not really")
    with pytest.raises(cgkit.CgError):
        cgkit.analyse(tmp_path / "foreign.parquet")
    with pytest.raises(cgkit.CgError, match="shear.rate"):
        cgkit.run({"shear": {"rate": -1.0}}, tmp_path / "r", progress=False)
    assert not (tmp_path / "r").exists()


def test_ctrl_c_stops_a_run_at_its_checkpoint_and_resume_finishes_it(run_dir, tmp_path):
    """SIGINT during cgkit.run raises KeyboardInterrupt once the run has
    stopped; the folder resumes to the same tables, byte for byte in
    content, as the CLI's uninterrupted run of the same configuration."""
    out = tmp_path / "interrupted"
    script = textwrap.dedent(
        f"""
        import os, signal, sys, cgkit
        def progress(phase, fraction, strain, total):
            if strain > 0.6:
                os.kill(os.getpid(), signal.SIGINT)
        try:
            cgkit.run({CONFIG!r}, {str(out)!r}, threads=1, progress=progress)
        except KeyboardInterrupt as e:
            # the message says where the run stopped and how to go on
            sys.exit(42 if "cgkit.resume" in str(e) else 43)
        sys.exit(0)
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 42, done.stderr
    status = json.loads((out / "status.json").read_text())
    assert status["phase"] != "finished" and 0.5 <= status["strain"] < 2.0, status
    report = cgkit.resume(out, threads=1, progress=False)
    assert report["finished"] and report["strain"] == pytest.approx(2.0, abs=1e-3)
    for file in ["run.parquet", "contacts.parquet", "series.parquet"]:
        a = without_metadata(pq.read_table(out / file))
        b = without_metadata(pq.read_table(run_dir / file))
        assert a.equals(b), file


def test_the_example_notebook_runs_in_a_real_kernel(tmp_path):
    """docs/examples/execute.py builds the notebook and executes it with
    nbclient; every cell must run, and the outputs say what each step did."""
    pytest.importorskip("nbclient")
    out = tmp_path / "tour.ipynb"
    done = subprocess.run([sys.executable, str(ROOT / "docs" / "examples" / "execute.py"), str(out)],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    import nbformat

    nb = nbformat.read(out, 4)
    text = ""
    images = 0
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            assert o.output_type != "error", o
            text += o.get("text", "")
            images += "image/png" in o.get("data", {})
    for needle in ["steps to strain 3.000", "eta", "one frame at strain", "layered", "p* 1e-02: mu_0", "p* 1e-03: mu_0"]:
        assert needle in text, needle
    assert images == 2


def same_tables(a: Path, b: Path):
    for file in ["run.parquet", "contacts.parquet", "series.parquet"]:
        ta, tb = (without_metadata(pq.read_table(d / file)) for d in (a, b))
        assert ta.num_rows > 0 and ta.equals(tb), file


def test_import_lammps_is_cg_import_lammps(run_dir, tmp_path):
    dump = tmp_path / "run.dump"
    cg("export", run_dir, "--format", "lammps", "--out", dump)
    cg("import", "lammps", dump, "--out", tmp_path / "cli", "--rate", "0.01", "--frame", "centre")
    report = cgkit.import_lammps(dump, tmp_path / "py", config={"shear": {"rate": 0.01}}, frame="centre")
    assert report["n"] == 300 and report["frames"] == 5 and report["contacts"] is None
    same_tables(tmp_path / "cli", tmp_path / "py")
    with pytest.raises(ValueError, match="frame="):
        cgkit.import_lammps(dump, tmp_path / "x", frame="upper")
    with pytest.raises(cgkit.CgError, match="no such file"):
        cgkit.import_lammps(tmp_path / "missing.dump", tmp_path / "y")
    with pytest.raises(cgkit.CgError, match="contact-columns"):
        cgkit.import_lammps(dump, tmp_path / "z", contacts=dump, contact_columns=["id1", "id1"])
    assert not any((tmp_path / d).exists() for d in "xyz")


def test_import_mercury_is_cg_import_mercury(run_dir, tmp_path):
    """A .data file in MercuryDPM's 3D layout (written here from the run's
    snapshots, as crates/cli/tests/interop.rs writes it) imports to the same
    folder through either front end; a rate the .restart contradicts would
    be refused by both (that path is the library's, tested there)."""
    p = pq.read_table(run_dir / "run.parquet")
    lines = []
    for step in np.unique(p["step"].to_numpy()):
        s = p.filter(p["step"].to_numpy() == step)
        box = [s[c][0].as_py() for c in ("box_x", "box_y", "box_z")]
        lines.append(f"{s.num_rows} {s['time'][0].as_py()!r} 0 0 0 {box[0]!r} {box[1]!r} {box[2]!r}")
        cols = [s[c].to_numpy() for c in ("x", "y", "z", "vx", "vy", "vz", "radius")]
        for row in zip(*cols):
            lines.append(" ".join(repr(float(v)) for v in row) + " 0 0 0 0 0 0 0")
    (tmp_path / "shear.data").write_text("\n".join(lines) + "\n")
    cg("import", "mercury", tmp_path / "shear", "--out", tmp_path / "cli", "--rate", "0.01")
    report = cgkit.import_mercury(tmp_path / "shear", tmp_path / "py", rate=0.01)
    assert report["n"] == 300 and report["frames"] == 5
    same_tables(tmp_path / "cli", tmp_path / "py")


def test_a_run_shows_a_progress_bar_where_tqdm_is_installed(tmp_path):
    """progress=True draws tqdm's bar (to stderr, as tqdm does), through
    preparation and shear, and the run finishes as without it."""
    pytest.importorskip("tqdm")
    out = tmp_path / "bar"
    script = f"import cgkit; print(cgkit.run({CONFIG!r}, {str(out)!r}, threads=1)['finished'])"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == "True", done.stderr
    assert "(shearing)" in done.stderr and "strain" in done.stderr, done.stderr[-2000:]


def test_what_the_cli_refuses_the_module_refuses(run_dir, tmp_path):
    """The checks the command line's flag parsers make are the libraries'
    (or the module's) too: a density or a strain that is not one, an empty
    folder name, contact columns without their file, a dict key that would
    add settings to the TOML it becomes; nothing is written."""
    with pytest.raises(cgkit.CgError, match="density"):
        cgkit.profile(run_dir, density=-1.0)
    with pytest.raises(cgkit.CgError, match="density"):
        cgkit.profile(run_dir, density=float("nan"))
    with pytest.raises(cgkit.CgError, match="from-strain"):
        cgkit.analyse(run_dir, from_strain=-1.0)
    with pytest.raises(cgkit.CgError, match="from-strain"):
        cgkit.layers(run_dir, from_strain=-1.0)
    with pytest.raises(ValueError, match="out: an empty path"):
        cgkit.run({"system": {"n": 300}}, "", progress=False)
    with pytest.raises(ValueError, match="stiffness"):
        cgkit.coarse_grain(**frame(run_dir, 1.0), density=2000.0, stiffness=0.0)
    dump = tmp_path / "d.dump"
    cg("export", run_dir, "--format", "lammps", "--out", dump)
    with pytest.raises(cgkit.CgError, match="contact-columns"):
        cgkit.import_lammps(dump, tmp_path / "i", contact_columns="id1,id2,fx,fy,fz")
    with pytest.raises(cgkit.CgError, match="unknown field"):
        cgkit.run({"system": {"n = 100\n[shear]\nrate": 0.5}}, tmp_path / "k", progress=False)
    with pytest.raises(cgkit.CgError, match="threads"):
        cgkit.run({"system": {"n": 300}}, tmp_path / "t", threads=10**6, progress=False)
    assert not any((tmp_path / d).exists() for d in ["i", "k", "t"])


def test_a_memory_limit_of_the_process_is_respected(run_dir):
    """Under `ulimit -v` (a container's or a job's cap) a request past it
    is refused with the numbers instead of the allocation aborting the
    interpreter."""
    script = (
        "import cgkit, sys\n"
        "try:\n"
        f"    cgkit.profile({str(run_dir)!r}, points=2 * 10**7)\n"
        "except cgkit.CgError as e:\n"
        "    sys.exit(42 if 'GB' in str(e) else 43)\n"
    )
    done = subprocess.run(["bash", "-c", f'ulimit -v 3000000; exec "{sys.executable}" -c "$0"', script],
                          capture_output=True, text=True)
    assert done.returncode == 42, (done.returncode, done.stderr[-2000:])


def test_a_progress_callback_that_raises_stops_the_run_with_its_first_error(tmp_path):
    calls = []

    def progress(phase, fraction, strain, total):
        calls.append(phase)
        raise RuntimeError(f"callback error {len(calls)}")

    with pytest.raises(RuntimeError, match="callback error 1$"):
        cgkit.run(CONFIG, tmp_path / "cb", threads=1, progress=progress)
    assert len(calls) == 1
    report = cgkit.resume(tmp_path / "cb", threads=1, progress=False)
    assert report["finished"]
