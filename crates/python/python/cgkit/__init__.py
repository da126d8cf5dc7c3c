"""cgkit: the cg toolkit's libraries from Python.

Run folders as Arrow tables, the steady-state analysis and the structure
verdict as dicts, coarse-graining (of a run, or of anyone's arrays,
exact across Lees-Edwards images) as tables, and runs from a notebook with
a progress bar that Ctrl-C stops at the last checkpoint.

Every number comes from the library function the ``cg`` command line
calls for the same request; this module only carries the arguments in
and the results out. Units are the run's (docs/schema.md): lengths in
particle radii of the paper's system, times in its time unit, stresses in
mass / (length time^2).

>>> import cgkit
>>> r = cgkit.open("runs/demo/phi0.600_rate1em2_seed1")
>>> r.params["system"]["phi"]
>>> series = r.to_polars("series")
>>> cgkit.analyse(r.path)["eta"]
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Optional, Union

from . import _native
from ._native import CgError

__all__ = [
    "CgError",
    "Run",
    "open",
    "analyse",
    "layers",
    "profile",
    "coarse_grain",
    "run",
    "resume",
    "import_lammps",
    "import_mercury",
]

PathLike = Union[str, "os.PathLike[str]"]


class Run:
    """A run folder made by ``cg run`` (or ``cg import``).

    ``params`` is its configuration as a dict (``None`` for tables made
    elsewhere); ``particles()``, ``contacts()`` and ``series()`` are its
    tables as ``pyarrow.Table`` (zero-copy from the Rust reader), with the
    file's metadata on their schemas.
    """

    def __init__(self, path: PathLike):
        self.path = os.fspath(path)
        text = _native.params_json(self.path)
        self.params: Optional[dict] = None if text is None else json.loads(text)

    def __repr__(self) -> str:
        return f"cgkit.Run({self.path!r})"

    def table(self, which: str):
        """The table ``which`` (``"particles"``, ``"contacts"`` or ``"series"``) as a pyarrow.Table."""
        return _native.read_table(self.path, which)

    def particles(self):
        """Particle snapshots: one row per particle per snapshot (docs/schema.md)."""
        return self.table("particles")

    def contacts(self):
        """Contact snapshots: one row per contact per snapshot (docs/schema.md)."""
        return self.table("contacts")

    def series(self):
        """The global time series: one row per ``output.series_every`` of strain."""
        return self.table("series")

    def to_polars(self, which: str = "particles"):
        """The table ``which`` as a polars DataFrame (polars must be installed)."""
        import polars as pl

        return pl.from_arrow(self.table(which))

    def to_pandas(self, which: str = "particles"):
        """The table ``which`` as a pandas DataFrame (pandas must be installed)."""
        return self.table(which).to_pandas()


def open(path: PathLike) -> Run:  # noqa: A001 - the module's verb, as in cg
    """Open the run folder at ``path`` (or one of its tables)."""
    return Run(path)


def analyse(path: PathLike, from_strain: Optional[float] = None, structure: bool = True) -> dict:
    """The steady-state summary of a run, the dict ``cg analyse --json`` prints.

    ``from_strain`` starts the window (default: the steady-state rule of
    docs/analysis.md); ``structure=False`` leaves out the structure verdicts
    (``cg analyse --no-structure``).
    """
    return json.loads(_native.analyse_json(os.fspath(path), from_strain, structure))


def layers(path: PathLike, from_strain: Optional[float] = None) -> dict:
    """The structure verdict of a run, the dict ``cg layers --json`` prints.

    Over the steady window ``cg analyse`` reports unless ``from_strain`` is
    given. Where the series is too short for that rule, the window is the
    second half of the snapshots and the dict's ``"note"`` says so.
    """
    text, note = _native.layers_json(os.fspath(path), from_strain)
    out = json.loads(text)
    if note is not None:
        out["note"] = note
    return out


def profile(
    path: PathLike,
    kernel: str = "lucy",
    width: Optional[float] = None,
    points: int = 200,
    imposed: bool = False,
    from_strain: Optional[float] = None,
    to_strain: Optional[float] = None,
    density: Optional[float] = None,
    per_snapshot: bool = False,
    every: Optional[float] = None,
):
    """Coarse-grained profiles along y of a run, the table ``cg profile`` writes.

    ``kernel`` is ``"lucy"``, ``"gauss"`` or ``"heaviside"`` of ``width``
    (length units; default half the mean diameter), on ``points`` bins; the
    window is the snapshots with strain in ``[from_strain, to_strain]``.
    Its first window (``window == 0``) is the mean; ``per_snapshot`` adds
    each snapshot's, ``every`` windows of that much strain in order (the
    fields in time). ``imposed`` takes velocity fluctuations about the
    imposed profile instead of the local mean. ``density`` (mass/length^3)
    is needed for runs that carry no configuration.
    """
    return _native.profile(
        os.fspath(path), kernel, width, points, imposed, from_strain, to_strain, density, per_snapshot, every
    )


def coarse_grain(
    positions,
    velocities,
    radii,
    box,
    density: float,
    offset: float = 0.0,
    shear_rate: float = 0.0,
    contacts=None,
    forces=None,
    branches=None,
    kernel: str = "lucy",
    width: Optional[float] = None,
    points: int = 200,
    imposed: bool = False,
    stiffness: Optional[float] = None,
    diameter: Optional[float] = None,
):
    """Coarse-grain one frame from any code into profiles along y.

    ``positions`` and ``velocities`` (lab frame) are ``(n, 3)`` arrays,
    ``radii`` ``(n,)``, ``box`` the sides ``(lx, ly, lz)`` of a
    Lees-Edwards box whose image above sits ``offset`` further along x
    (folded into ``[-lx/2, lx/2]``) and moves at ``shear_rate * ly``;
    positions lie in ``[0, L)``. ``contacts`` is an ``(m, 2)`` integer array
    of row indices and ``forces`` ``(m, 3)`` the force on the first by the
    second: the contact stress is spread along each branch vector, from the
    second's image to the first: ``branches`` ``(m, 3)`` where given (what
    the code that made the frame used), else the pair's minimum image
    across the sheared boundary. ``density`` is
    the particles' mass density; ``stiffness`` (the contact stiffness) only
    scales the dimensionless columns (NaN without it); ``diameter`` (the
    mean diameter d_p, default the mean of ``2 * radii``) sets the default
    kernel width (half of it) and the dimensionless numbers.

    Returns the table ``cg profile`` writes for one snapshot. Bad arrays
    raise ``ValueError`` naming the argument.
    """
    import numpy as np

    def f64(name, a, ndim):
        a = np.ascontiguousarray(a, dtype=np.float64)
        if a.ndim != ndim:
            raise ValueError(f"{name}: {a.ndim} dimensions; give {ndim}")
        return a

    pairs = None
    if contacts is not None:
        pairs = np.ascontiguousarray(contacts)
        if not np.issubdtype(pairs.dtype, np.integer) or pairs.ndim != 2:
            raise ValueError("contacts: give an (m, 2) array of integer row indices")
        pairs = pairs.astype(np.int64, copy=False)
    return _native.coarse_grain(
        f64("positions", positions, 2),
        f64("velocities", velocities, 2),
        f64("radii", radii, 1),
        f64("box", box, 1),
        float(density),
        float(offset),
        float(shear_rate),
        pairs,
        None if forces is None else f64("forces", forces, 2),
        None if branches is None else f64("branches", branches, 2),
        kernel,
        width,
        points,
        imposed,
        stiffness,
        diameter,
    )


def _bar(progress: Any, label: str):
    """A progress callback: tqdm's bar where tqdm is installed and
    ``progress`` is true, ``progress`` itself where it is a callable."""
    if callable(progress):
        return progress, None
    if not progress:
        return None, None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None, None
    bar = tqdm(total=1000, desc=label, unit="‰")
    state = {"phase": None}

    def update(phase: str, fraction: float, strain: float, strain_total: float):
        if phase != state["phase"]:
            state["phase"] = phase
            bar.set_description(f"{label} ({phase})")
        done = fraction if phase == "preparing" else strain / max(strain_total, 1e-300)
        bar.n = int(1000 * min(max(done, 0.0), 1.0))
        bar.set_postfix_str(f"strain {strain:.3f} of {strain_total:g}")
        bar.refresh()

    return update, bar


def _supervised(call, progress, label):
    update, bar = _bar(progress, label)
    try:
        return call(update)
    finally:
        if bar is not None:
            bar.close()


def _config_text(config) -> str:
    """TOML text from a TOML file, TOML text or a dict of sections (None: the defaults)."""
    if config is None:
        return ""
    if isinstance(config, dict):
        return _toml(config)
    if isinstance(config, os.PathLike):
        return Path(config).read_text()
    if not isinstance(config, str):
        raise TypeError(f"config: {type(config).__name__}; give a TOML file's path, TOML text or a dict of sections")
    if "\n" not in config and Path(config).is_file():
        return Path(config).read_text()
    if "=" not in config:
        # TOML text always holds a `key = value`
        raise ValueError(f"config: {config!r} is neither a file nor TOML text")
    return config


def run(config: Union[PathLike, dict, str], out: PathLike, threads: int = 0, progress: Any = True) -> dict:
    """Run a simulation into the new folder ``out``, as ``cg run --config``.

    ``config`` is a TOML file (the sections of data/paper.toml), TOML text,
    or a dict of those sections. ``threads=0`` uses every core.
    ``progress`` is True for a tqdm bar (where tqdm is installed), a
    callable ``f(phase, fraction, strain, strain_total)``, or False. The run
    releases the GIL; Ctrl-C (KeyboardInterrupt) stops it at its last
    checkpoint, and ``resume(out)`` goes on from there. Returns the run's
    report (steps, strain, wall time, ``finished``).
    """
    text = _config_text(config)
    return _supervised(
        lambda update: _native.run_toml(text, os.fspath(out), threads, update), progress, os.fspath(out)
    )


def resume(dir: PathLike, threads: int = 0, strain: Optional[float] = None, progress: Any = True) -> dict:
    """Continue the run in ``dir`` from its last checkpoint, to its own strain
    or to ``strain`` (``cg run --resume DIR [--strain S]``)."""
    return _supervised(
        lambda update: _native.resume(os.fspath(dir), threads, strain, update), progress, os.fspath(dir)
    )


def import_lammps(
    dump: PathLike,
    out: PathLike,
    contacts: Optional[PathLike] = None,
    contact_columns: Optional[list] = None,
    config=None,
    dt: Optional[float] = None,
    frame: str = "lower",
) -> dict:
    """A LAMMPS text dump as the run folder ``out``, as ``cg import lammps``.

    ``contacts`` is the run's ``dump local`` of ``compute property/local
    patom1 patom2`` and ``compute pair/local fx fy fz`` (its forces become the
    contact table; without it contacts are rebuilt from the contact law);
    ``contact_columns`` names its ENTRIES columns (``id1``, ``id2``, ``fx``,
    ``fy``, ``fz``, ``-`` to skip). ``config`` (a TOML file, text or dict) gives
    the contact law, density and shear rate; ``dt`` the run's time step
    (default the configuration's); ``frame`` the dump's velocity frame
    (``"lower"``: LAMMPS's lower boundary at rest; ``"centre"``). Returns
    frames, n, phi, strain, notes and the contact file used.
    """
    return _native.import_lammps(
        os.fspath(dump),
        os.fspath(out),
        _config_text(config),
        None if contacts is None else os.fspath(contacts),
        None if contact_columns is None else (
            contact_columns.split(",") if isinstance(contact_columns, str) else list(contact_columns)
        ),
        dt,
        frame,
    )


def import_mercury(
    name: PathLike,
    out: PathLike,
    config=None,
    rate: Optional[float] = None,
    dt: Optional[float] = None,
    frame: str = "centre",
) -> dict:
    """A MercuryDPM run ``name`` (``name.data``, with ``name.fstat`` and
    ``name.restart`` where present) as the run folder ``out``, as ``cg import
    mercury``. A ``.restart``'s shear rate, time step and species are the
    run's (a ``rate`` or ``dt`` that disagrees is refused); ``rate`` is the
    shear rate where the files do not give one."""
    return _native.import_mercury(os.fspath(name), os.fspath(out), _config_text(config), rate, dt, frame)


def _toml(sections: dict) -> str:
    """A dict of sections of scalars (and lists of scalars) as TOML."""

    import numbers
    import re

    def key(k):
        if not isinstance(k, str):
            raise ValueError(f"config: key {k!r} is not a string")
        # a bare key as it is, any other quoted: a key cannot add settings
        return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False)

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, numbers.Integral):
            return str(int(v))
        if isinstance(v, numbers.Real):
            return repr(float(v))
        if isinstance(v, str):
            return json.dumps(v, ensure_ascii=False)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise ValueError(f"config: {v!r} is not a TOML scalar or list")

    lines = []
    for name, body in sections.items():
        if not isinstance(body, dict):
            raise ValueError(f"config: section {name!r} must be a dict of settings")
        lines.append(f"[{key(name)}]")
        lines.extend(f"{key(k)} = {value(v)}" for k, v in body.items())
    return "\n".join(lines) + "\n"
