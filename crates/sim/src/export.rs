//! Snapshots in the text formats particle viewers and other codes read:
//! extended XYZ (OVITO, ASE, VMD) and the LAMMPS text dump (OVITO,
//! LAMMPS's `read_dump`, ASE).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::LeesEdwardsBox;
    use crate::rng::Rng;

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
