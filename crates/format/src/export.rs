//! Snapshots in the formats particle viewers and other codes read:
//! extended XYZ (OVITO, ASE, VMD), the LAMMPS text dump (OVITO, LAMMPS's
//! `read_dump`, ASE) and HOOMD's GSD (OVITO, the `gsd` Python package,
//! freud, HOOMD-blue).
//!
//! Both carry the sheared cell rather than the orthogonal box: the cell
//! vectors are `a = (lx, 0, 0)`, `b = (offset, ly, 0)`, `c = (0, 0, lz)`, the
//! Lees-Edwards image above displaced by `offset` as LAMMPS's `xy` tilt
//! displaces it. Positions are mapped into that cell (the same points of
//! the periodic system), so a viewer draws them inside it. Velocities are
//! lab-frame, as in the run's files.

use std::io::{self, Write};

use glam::DVec3;

use crate::read::Snapshot;

/// A position of `snap` folded into its sheared cell: along `a` into
/// `[0, lx)` at its height, y and z as they are.
fn in_cell(snap: &Snapshot, p: DVec3) -> DVec3 {
    let b = &snap.sim_box;
    let shift = p.y / b.ly * b.offset;
    DVec3::new(shift + (p.x - shift).rem_euclid(b.lx), p.y, p.z)
}

/// One frame of extended XYZ: the particle count, a comment line with the
/// `Lattice` (the sheared cell), the columns and the instant, then a line
/// per particle: species `P`, position, radius, velocity and, given
/// `layer`, each particle's y-layer index.
pub fn write_xyz(w: &mut impl Write, snap: &Snapshot, layer: Option<&[usize]>) -> io::Result<()> {
    let b = &snap.sim_box;
    writeln!(w, "{}", snap.pos.len())?;
    write!(
        w,
        "Lattice=\"{} 0 0 {} {} 0 0 0 {}\" Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3{} \
         pbc=\"T T T\" Time={} Strain={} Step={}",
        b.lx,
        b.offset,
        b.ly,
        b.lz,
        if layer.is_some() { ":layer:I:1" } else { "" },
        snap.time,
        snap.strain,
        snap.step
    )?;
    writeln!(w)?;
    for k in 0..snap.pos.len() {
        let (p, v) = (in_cell(snap, snap.pos[k]), snap.vel[k]);
        write!(
            w,
            "P {} {} {} {} {} {} {}",
            p.x, p.y, p.z, snap.radius[k], v.x, v.y, v.z
        )?;
        if let Some(l) = layer {
            write!(w, " {}", l[k])?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// One frame of a LAMMPS text dump with a triclinic box (`xy` the
/// Lees-Edwards offset, `xz = yz = 0`) and the columns `id type radius x y
/// z vx vy vz`, type 1 for every particle.
pub fn write_lammps(w: &mut impl Write, snap: &Snapshot) -> io::Result<()> {
    let b = &snap.sim_box;
    let xy = b.offset;
    writeln!(w, "ITEM: TIMESTEP\n{}", snap.step)?;
    writeln!(w, "ITEM: NUMBER OF ATOMS\n{}", snap.pos.len())?;
    // a tilted box's dump gives the bounds of the box that encloses it
    writeln!(w, "ITEM: BOX BOUNDS xy xz yz pp pp pp")?;
    writeln!(w, "{} {} {xy}", xy.min(0.0), b.lx + xy.max(0.0))?;
    writeln!(w, "0 {} 0", b.ly)?;
    writeln!(w, "0 {} 0", b.lz)?;
    writeln!(w, "ITEM: ATOMS id type radius x y z vx vy vz")?;
    for k in 0..snap.pos.len() {
        let (p, v) = (in_cell(snap, snap.pos[k]), snap.vel[k]);
        writeln!(
            w,
            "{} 1 {} {} {} {} {} {} {}",
            snap.id[k], snap.radius[k], p.x, p.y, p.z, v.x, v.y, v.z
        )?;
    }
    Ok(())
}

/// The GSD file (format 2.1, HOOMD schema 1.4) of `frames`, each a
/// snapshot and, where given, its particles' y-layer indices (chunk
/// `log/particles/layer`). HOOMD's box is centred on the origin with tilt
/// factor `xy = offset / ly`, and holds single-precision positions,
/// velocities and diameters: positions are mapped into the sheared cell,
/// then shifted by its centre.
pub fn gsd(frames: &[(&Snapshot, Option<&[usize]>)]) -> Vec<u8> {
    // GSD's type codes
    const U8: u8 = 1;
    const U32: u8 = 3;
    const U64: u8 = 4;
    const I8: u8 = 5;
    const F32: u8 = 9;
    let f32s = |v: &mut dyn Iterator<Item = f64>| -> Vec<u8> {
        v.flat_map(|x| (x as f32).to_le_bytes()).collect()
    };
    let mut g = Gsd::default();
    for (k, (snap, layer)) in frames.iter().enumerate() {
        let b = &snap.sim_box;
        let n = snap.pos.len();
        let centre = 0.5 * DVec3::new(b.lx + b.offset, b.ly, b.lz);
        g.chunk(
            k,
            "configuration/step",
            1,
            1,
            U64,
            snap.step.to_le_bytes().to_vec(),
        );
        g.chunk(k, "configuration/dimensions", 1, 1, U8, vec![3]);
        let tilted = [b.lx, b.ly, b.lz, b.offset / b.ly, 0.0, 0.0];
        g.chunk(
            k,
            "configuration/box",
            6,
            1,
            F32,
            f32s(&mut tilted.into_iter()),
        );
        g.chunk(
            k,
            "particles/N",
            1,
            1,
            U32,
            (n as u32).to_le_bytes().to_vec(),
        );
        g.chunk(k, "particles/types", 1, 2, I8, b"P\0".to_vec());
        g.chunk(k, "particles/typeid", n, 1, U32, vec![0; 4 * n]);
        let mut pos = snap
            .pos
            .iter()
            .flat_map(|&p| (in_cell(snap, p) - centre).to_array());
        g.chunk(k, "particles/position", n, 3, F32, f32s(&mut pos));
        let mut vel = snap.vel.iter().flat_map(|v| v.to_array());
        g.chunk(k, "particles/velocity", n, 3, F32, f32s(&mut vel));
        let mut diameter = snap.radius.iter().map(|r| 2.0 * r);
        g.chunk(k, "particles/diameter", n, 1, F32, f32s(&mut diameter));
        if let Some(l) = layer {
            let data = l.iter().flat_map(|&x| (x as u32).to_le_bytes()).collect();
            g.chunk(k, "log/particles/layer", n, 1, U32, data);
        }
    }
    g.finish(frames.len())
}

/// A GSD file being written: the chunks after room for the header, and
/// the index and names that [`Gsd::finish`] appends.
struct Gsd {
    out: Vec<u8>,
    names: Vec<&'static str>,
    index: Vec<[u8; 32]>,
}

/// Bytes of a GSD file header.
const GSD_HEADER: usize = 256;

impl Default for Gsd {
    fn default() -> Self {
        Self {
            out: vec![0; GSD_HEADER],
            names: Vec::new(),
            index: Vec::new(),
        }
    }
}

impl Gsd {
    /// Append the chunk `name` of `frame`: `n` rows of `m` values of GSD
    /// type `kind`, little-endian in `data`.
    fn chunk(
        &mut self,
        frame: usize,
        name: &'static str,
        n: usize,
        m: u32,
        kind: u8,
        data: Vec<u8>,
    ) {
        let id = self
            .names
            .iter()
            .position(|&x| x == name)
            .unwrap_or_else(|| {
                self.names.push(name);
                self.names.len() - 1
            });
        let mut e = [0u8; 32];
        e[0..8].copy_from_slice(&(frame as u64).to_le_bytes());
        e[8..16].copy_from_slice(&(n as u64).to_le_bytes());
        e[16..24].copy_from_slice(&(self.out.len() as i64).to_le_bytes());
        e[24..28].copy_from_slice(&m.to_le_bytes());
        e[28..30].copy_from_slice(&(id as u16).to_le_bytes());
        e[30] = kind;
        self.index.push(e);
        self.out.extend(data);
    }

    /// The file: the index (at least as many entries as `frames`, a zero
    /// location ends it), the names (each ended by a zero, then an empty
    /// one, in 64-byte blocks), and the header that points at both.
    fn finish(mut self, frames: usize) -> Vec<u8> {
        let index_location = self.out.len();
        let allocated = self.index.len().max(frames) + 1;
        for e in &self.index {
            self.out.extend_from_slice(e);
        }
        self.out.resize(index_location + 32 * allocated, 0);
        let namelist_location = self.out.len();
        for name in &self.names {
            self.out.extend_from_slice(name.as_bytes());
            self.out.push(0);
        }
        let blocks = (self.out.len() - namelist_location + 1).div_ceil(64);
        self.out.resize(namelist_location + 64 * blocks, 0);
        let mut h = Vec::with_capacity(GSD_HEADER);
        h.extend_from_slice(&0x65DF_65DF_65DF_65DFu64.to_le_bytes());
        for v in [index_location, allocated, namelist_location, blocks] {
            h.extend_from_slice(&(v as u64).to_le_bytes());
        }
        // schema hoomd 1.4, file format 2.1
        h.extend_from_slice(&((1u32 << 16) | 4).to_le_bytes());
        h.extend_from_slice(&((2u32 << 16) | 1).to_le_bytes());
        for text in ["cg", "hoomd"] {
            let mut field = [0u8; 64];
            field[..text.len()].copy_from_slice(text.as_bytes());
            h.extend_from_slice(&field);
        }
        h.resize(GSD_HEADER, 0);
        self.out[..GSD_HEADER].copy_from_slice(&h);
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::LeesEdwardsBox;
    use cg_model::rng::Rng;

    fn sheared(offset: f64) -> Snapshot {
        let b = LeesEdwardsBox {
            offset,
            ..LeesEdwardsBox::cubic(10.0)
        };
        let mut rng = Rng::new(4);
        let pos: Vec<DVec3> = (0..257)
            .map(|_| rng.point(DVec3::ZERO, DVec3::splat(10.0)))
            .collect();
        let vel = pos
            .iter()
            .map(|p| DVec3::new(p.y - 5.0, 0.0, 0.0))
            .collect();
        Snapshot::new(b, vec![1.0; pos.len()], pos, vel)
    }

    #[test]
    fn positions_lie_in_the_sheared_cell_and_are_the_same_points() {
        for offset in [0.0, 3.7, -4.99] {
            let s = sheared(offset);
            for &p in &s.pos {
                let q = in_cell(&s, p);
                // fractional coordinate along a in [0, 1)
                let f = (q.x - q.y / s.sim_box.ly * offset) / s.sim_box.lx;
                assert!((0.0..1.0).contains(&f) || (f - 1.0).abs() < 1e-12, "{f}");
                // the same point of the periodic system: a whole number of lx
                let k = (q.x - p.x) / s.sim_box.lx;
                assert!((k - k.round()).abs() < 1e-12 && q.y == p.y && q.z == p.z);
            }
        }
    }

    #[test]
    fn a_gsd_file_indexes_every_chunk_of_every_frame() {
        let (a, b) = (sheared(2.5), sheared(-1.0));
        let bytes = gsd(&[(&a, None), (&b, Some(&vec![1; b.pos.len()]))]);
        let u64_at = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().unwrap());
        assert_eq!(u64_at(0), 0x65DF_65DF_65DF_65DF);
        let (index, entries, names, blocks) = (u64_at(8), u64_at(16), u64_at(24), u64_at(32));
        assert_eq!(names + 64 * blocks, bytes.len() as u64);
        assert_eq!(bytes[bytes.len() - 1], 0, "the name list ends with a zero");
        let names: Vec<&str> = std::str::from_utf8(&bytes[names as usize..])
            .unwrap()
            .split('\0')
            .take_while(|n| !n.is_empty())
            .collect();
        // nine chunks a frame, the layer in the second only
        let used: Vec<usize> = (0..entries as usize)
            .map(|e| index as usize + 32 * e)
            .take_while(|&e| u64_at(e + 16) != 0)
            .collect();
        assert_eq!(used.len(), 9 + 10);
        assert_eq!(names.len(), 10);
        assert!(names.contains(&"particles/position") && names.contains(&"log/particles/layer"));
        // frame 1's box: the tilt factor offset / ly
        let e = used
            .iter()
            .find(|&&e| {
                u64_at(e) == 1
                    && names[u16::from_le_bytes([bytes[e + 28], bytes[e + 29]]) as usize]
                        == "configuration/box"
            })
            .unwrap();
        let at = u64_at(e + 16) as usize;
        let f =
            |k: usize| f32::from_le_bytes(bytes[at + 4 * k..at + 4 * k + 4].try_into().unwrap());
        assert_eq!((f(0), f(1), f(3)), (10.0, 10.0, -0.1));
    }

    #[test]
    fn a_frame_has_a_header_and_a_line_per_particle() {
        let s = sheared(2.5);
        let mut xyz = Vec::new();
        write_xyz(&mut xyz, &s, Some(&vec![3; s.pos.len()])).unwrap();
        let text = String::from_utf8(xyz).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "257");
        assert!(lines[1].starts_with("Lattice=\"10 0 0 2.5 10 0 0 0 10\""));
        assert!(lines[1].contains(":layer:I:1"));
        assert_eq!(lines.len(), 2 + 257);
        assert!(lines[2..].iter().all(|l| l.split(' ').count() == 9));
        let mut dump = Vec::new();
        write_lammps(&mut dump, &s).unwrap();
        let text = String::from_utf8(dump).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[5], "0 12.5 2.5");
        assert_eq!(lines[8], "ITEM: ATOMS id type radius x y z vx vy vz");
        assert_eq!(lines.len(), 9 + 257);
        // a negative tilt widens the bounds below
        let mut dump = Vec::new();
        write_lammps(&mut dump, &sheared(-4.0)).unwrap();
        assert_eq!(
            String::from_utf8(dump).unwrap().lines().nth(5),
            Some("-4 10 -4")
        );
    }
}
