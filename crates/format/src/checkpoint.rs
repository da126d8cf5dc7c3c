//! Checkpoints: the exact state of a run, so a resumed run continues bit for
//! bit as if it had never stopped.
//!
//! Layout: the magic `CGCKPT01`, a little-endian u64 header length, a JSON
//! header (parameters, protocol, clock, bookkeeping), the particle arrays as
//! raw little-endian numbers, and an FNV-1a checksum of everything before it.
//! Written under a temporary name and renamed, so the previous checkpoint
//! survives a crash during the write.

use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::FormatError;
use crate::output::Digests;
use cg_model::boundary::LeesEdwardsBox;
use cg_model::observe::EnergyAccount;
use cg_model::params::Params;
use cg_model::protocol::Protocol;
use cg_model::state::{Particles, ShearClock, State};

const MAGIC: &[u8; 8] = b"CGCKPT01";

/// Everything but the particle arrays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// The run's parameters.
    pub params: Params,
    /// How the packing was made.
    pub protocol: Protocol,
    /// Step since the shear started.
    pub step: u64,
    /// Time step.
    pub dt: f64,
    /// The box (offset included).
    pub sim_box: LeesEdwardsBox,
    /// Momentum handed out by boundary crossings so far.
    pub crossing_momentum: f64,
    /// When the shear rate last changed (zeros at one rate, and in
    /// checkpoints written before the shear-stress control).
    #[serde(default)]
    pub clock: ShearClock,
    /// The energy account so far (checkpoints written before it existed
    /// resume with an empty account).
    #[serde(default)]
    pub energy: EnergyAccount,
    /// Index of the next output part to write.
    pub next_part: u64,
    /// Neighbour-list builds so far (statistics only).
    pub list_builds: u64,
    /// Length and checksum of every part counted (`next_part` per table;
    /// empty in checkpoints written before digests were recorded).
    #[serde(default)]
    pub digests: Digests,
    /// Number of particles.
    pub n: usize,
    /// The pressure servo's rate of extension of the box height for the
    /// next step, `d ln L_y / dt`, 1/time (zero at fixed volume, and in
    /// checkpoints written before the servo existed).
    #[serde(default)]
    pub box_rate: f64,
    /// Whether the Lees-Edwards offset is summed step by step (under a
    /// servo, or in a run started from another's state, whose offset does
    /// not start at zero) rather than `shear_rate ly t`; false in
    /// checkpoints written before.
    #[serde(default)]
    pub summed_offset: bool,
}

/// Write a checkpoint of `state` atomically to `path`.
pub fn write(path: &Path, header: &Header, state: &State) -> Result<(), FormatError> {
    let p = &state.particles;
    let json = serde_json::to_vec(header).expect("header serialises");
    let n = p.len();
    let mut buf = Vec::with_capacity(64 + json.len() + n * (4 + 12 * 8));
    buf.extend_from_slice(MAGIC);
    buf.extend_from_slice(&(json.len() as u64).to_le_bytes());
    buf.extend_from_slice(&json);
    for &id in &p.id {
        buf.extend_from_slice(&id.to_le_bytes());
    }
    for arr in [&p.radius, &p.mass, &p.inv_mass] {
        for &v in arr.iter() {
            buf.extend_from_slice(&v.to_le_bytes());
        }
    }
    for arr in [&p.pos, &p.vel, &p.acc] {
        for v in arr.iter() {
            for c in v.to_array() {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let sum = crate::output::fnv1a(&buf);
    buf.extend_from_slice(&sum.to_le_bytes());
    crate::atomic::write(path, &buf)
}

/// Read a checkpoint back, verifying its checksum.
pub fn read(path: &Path) -> Result<(Header, State), FormatError> {
    let buf = crate::atomic::read_input(path, u64::MAX)?;
    let bad = |m: &str| FormatError::format(path, format!("not a usable checkpoint: {m}"));
    if buf.is_empty() {
        return Err(bad("empty (truncated to nothing)"));
    }
    if !MAGIC.starts_with(&buf[..buf.len().min(8)]) {
        return Err(bad("wrong magic number (not a cg checkpoint)"));
    }
    if buf.len() < 24 {
        let unit = if buf.len() == 1 { "byte" } else { "bytes" };
        return Err(bad(&format!("truncated ({} {unit})", buf.len())));
    }
    let (body, tail) = buf.split_at(buf.len() - 8);
    if crate::output::fnv1a(body) != u64::from_le_bytes(tail.try_into().expect("8 bytes")) {
        return Err(bad("checksum mismatch (truncated or damaged)"));
    }
    let hlen = u64::from_le_bytes(body[8..16].try_into().expect("8 bytes")) as usize;
    let json = body
        .get(16..16 + hlen)
        .ok_or_else(|| bad("header runs past the end"))?;
    let header: Header =
        serde_json::from_slice(json).map_err(|e| bad(&format!("bad header: {e}")))?;
    let n = header.n;
    let mut at = 16 + hlen;
    if body.len() != at + n * (4 + 12 * 8) {
        return Err(bad("array section has the wrong length"));
    }
    let mut take = |len: usize| {
        let s = &body[at..at + len];
        at += len;
        s
    };
    let id = take(4 * n)
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().expect("4")))
        .collect();
    let mut floats = |count: usize| -> Vec<f64> {
        take(8 * count)
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8")))
            .collect()
    };
    let (radius, mass, inv_mass) = (floats(n), floats(n), floats(n));
    let vecs = |v: Vec<f64>| -> Vec<DVec3> { v.chunks_exact(3).map(DVec3::from_slice).collect() };
    let (pos, vel, acc) = (
        vecs(floats(3 * n)),
        vecs(floats(3 * n)),
        vecs(floats(3 * n)),
    );
    let state = State {
        particles: Particles {
            id,
            radius,
            mass,
            inv_mass,
            pos,
            vel,
            acc,
        },
        sim_box: header.sim_box,
        step: header.step,
        dt: header.dt,
        crossing_momentum: header.crossing_momentum,
        clock: header.clock,
    };
    Ok((header, state))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::rng::Rng;

    /// A double drawn from the whole range of bit patterns that are finite,
    /// so that awkward mantissas (the ones a fast but inexact decimal parser
    /// gets one ulp wrong) come up often.
    fn any_double(rng: &mut Rng) -> f64 {
        loop {
            let x = f64::from_bits(rng.next_u64());
            if x.is_finite() {
                return x;
            }
        }
    }

    /// Every float of the header comes back bit for bit, for many random
    /// values, not only the few a run happens to hold.
    #[test]
    fn every_header_float_round_trips_exactly() {
        let mut rng = Rng::new(7);
        let state = State {
            particles: Particles::new(vec![1.0], 1.0, vec![DVec3::splat(0.5)]),
            sim_box: LeesEdwardsBox::cubic(3.0),
            step: 0,
            dt: 0.01,
            crossing_momentum: 0.0,
            clock: Default::default(),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.bin");
        for _ in 0..300 {
            let mut params = Params::default();
            params.system.phi = any_double(&mut rng);
            params.shear.rate = any_double(&mut rng);
            params.shear.background_drag = any_double(&mut rng);
            params.contact.restitution = rng.uniform();
            let mut header = Header {
                params,
                protocol: Protocol {
                    insert_phi: any_double(&mut rng),
                    insert_side: any_double(&mut rng),
                    side: rng.range(10.0, 40.0),
                    phi: rng.uniform(),
                    compress_steps: rng.next_u64(),
                    relax_steps: 0,
                    residual_force: any_double(&mut rng),
                    max_overlap: any_double(&mut rng),
                    coordination: any_double(&mut rng),
                    description: String::new(),
                },
                step: rng.next_u64(),
                dt: any_double(&mut rng),
                sim_box: LeesEdwardsBox {
                    lx: rng.range(10.0, 40.0),
                    ly: any_double(&mut rng),
                    lz: any_double(&mut rng),
                    offset: any_double(&mut rng),
                    shear_rate: any_double(&mut rng),
                },
                crossing_momentum: any_double(&mut rng),
                clock: ShearClock {
                    time: any_double(&mut rng),
                    strain: any_double(&mut rng),
                },
                energy: EnergyAccount {
                    shear_work: any_double(&mut rng),
                    contact_dissipation: any_double(&mut rng),
                    drag_dissipation: any_double(&mut rng),
                    control_work: any_double(&mut rng),
                    last: Default::default(),
                },
                next_part: 3,
                list_builds: 5,
                // u64 beyond f64's 2^53 must come back exactly too
                digests: [(
                    "run.parquet".to_string(),
                    vec![crate::output::PartDigest {
                        bytes: rng.next_u64(),
                        fnv1a: rng.next_u64(),
                        values: Some(rng.next_u64()),
                        metadata: Some(rng.next_u64()),
                    }],
                )]
                .into(),
                n: 1,
                box_rate: any_double(&mut rng),
                summed_offset: true,
            };
            header.energy.last.shear = any_double(&mut rng);
            write(&path, &header, &state).unwrap();
            let (back, _) = read(&path).unwrap();
            // Debug prints each double in full, so equal text is equal bits
            // (and -0.0 stays apart from 0.0)
            assert_eq!(format!("{back:?}"), format!("{header:?}"));
        }
    }

    /// A file too short to be a checkpoint says which way it is broken:
    /// empty, cut off after the magic number's start, or not ours at all.
    #[test]
    fn short_files_say_how_they_are_broken() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.bin");
        for (bytes, says) in [
            (&b""[..], "empty"),
            (&MAGIC[..1], "truncated (1 byte)"),
            (&MAGIC[..], "truncated (8 bytes)"),
            (b"PAR1 what is this", "wrong magic number"),
            (b"C", "truncated"),
            (b"X", "wrong magic number"),
        ] {
            std::fs::write(&path, bytes).unwrap();
            let e = read(&path).unwrap_err().to_string();
            assert!(e.contains(says), "{bytes:?}: {e}");
        }
    }
}
