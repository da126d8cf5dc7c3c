"""Read cg's exports with ASE and compare them with what the run holds.

Usage: python3 check_export.py EXPECTED.json RUN.xyz RUN.dump RUN.gsd

EXPECTED.json: {"frames": [{"cell": [lx, offset, ly, lz], "radius": [...],
"pos": [[x, y, z], ...], "vel": [[vx, vy, vz], ...]}, ...], "dump_every": K}
with the run's own positions (in its orthogonal box). Positions must agree
as points of the periodic system: the same fractional coordinates, modulo
whole cells; the GSD (read by the gsd package, single precision) holds
the same frames, box, diameters, velocities and layer indices, its
positions the XYZ's shifted to the cell's centre. Exits non-zero, saying
what differs, on any mismatch.
"""

import json
import sys

import ase.io
import gsd.hoomd
import numpy as np


def same_points(cell, got, want):
    frac = np.linalg.solve(cell.T, (got - want).T).T
    return np.abs(frac - np.round(frac)).max() < 1e-9


def main():
    expected = json.load(open(sys.argv[1]))
    frames = expected["frames"]
    xyz = ase.io.read(sys.argv[2], index=":", format="extxyz")
    assert len(xyz) == len(frames), f"{len(xyz)} XYZ frames, {len(frames)} snapshots"
    for k, (a, f) in enumerate(zip(xyz, frames)):
        lx, off, ly, lz = f["cell"]
        cell = np.array([[lx, 0, 0], [off, ly, 0], [0, 0, lz]])
        assert np.allclose(a.cell.array, cell, rtol=1e-12, atol=1e-12), (k, a.cell.array, cell)
        assert a.pbc.all(), k
        assert len(a) == len(f["radius"]), (k, len(a))
        assert np.allclose(a.arrays["radius"], f["radius"], rtol=1e-15), k
        assert np.allclose(a.arrays["velo"], f["vel"], rtol=1e-15, atol=0), k
        assert same_points(cell, a.positions, np.array(f["pos"])), k
        layer = a.arrays["layer"]
        assert layer.min() >= 0 and layer.max() < len(a), k
        # inside the sheared cell, as a viewer draws it
        frac = np.linalg.solve(cell.T, a.positions.T).T
        assert frac.min() > -1e-12 and frac.max() < 1 + 1e-12, (k, frac.min(), frac.max())
    dump = ase.io.read(sys.argv[3], index=":", format="lammps-dump-text")
    every = expected["dump_every"]
    assert len(dump) == len(frames[::every]), (len(dump), len(frames))
    for a, x in zip(dump, xyz[::every]):
        assert np.allclose(a.cell.array, x.cell.array, rtol=1e-12, atol=1e-12)
        assert np.allclose(a.positions, x.positions, rtol=1e-12, atol=1e-12)
    traj = gsd.hoomd.open(sys.argv[4])
    assert len(traj) == len(frames), (len(traj), len(frames))
    for k, (g, x, f) in enumerate(zip(traj, xyz, frames)):
        lx, off, ly, lz = f["cell"]
        single = 1e-6  # float32: 6e-8 relative, with room for the sums
        box = g.configuration.box
        assert np.allclose(box[:3], [lx, ly, lz], rtol=single) and abs(box[3] * ly - off) < single * lx, (k, box)
        assert g.particles.N == len(x) and list(g.particles.types) == ["P"], k
        assert np.allclose(g.particles.diameter, 2 * np.array(f["radius"]), rtol=single), k
        assert np.allclose(g.particles.velocity, f["vel"], rtol=single, atol=single * lx * 0.1), k
        centre = 0.5 * (x.cell.array[0] + x.cell.array[1] + x.cell.array[2])
        assert np.abs(g.particles.position - (x.positions - centre)).max() < single * lx * 10, k
        assert (g.log["particles/layer"] == x.arrays["layer"]).all(), k
    print(f"ok: {len(xyz)} XYZ frames, {len(dump)} dump frames, {len(traj)} GSD frames, {len(xyz[0])} particles")


if __name__ == "__main__":
    main()
