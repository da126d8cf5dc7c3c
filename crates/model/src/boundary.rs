//! The Lees-Edwards periodic box: the one home of the image rule.
//!
//! The box spans `[0, lx) x [0, ly) x [0, lz)`. It is periodic in x and z.
//! Along y (the gradient direction) the copy of the box above, at `y + ly`, is
//! displaced in x by `offset` and moves at `+shear_rate * ly` in x relative to
//! the primary box; the copy below is displaced by `-offset` and moves at
//! `-shear_rate * ly`. The imposed streaming profile is
//! `v_stream(y) = shear_rate * (y - ly/2)`, so the box centre is at rest and
//! the images move at `+-shear_rate * ly / 2` relative to it (the paper's
//! `V_x`, with `shear_rate = 2 V_x / L`).
//!
//! Everything that needs a periodic image — the simulator's neighbour search
//! and forces, the coarse-graining's kernel sums, the structure code's
//! neighbour shells — calls [`LeesEdwardsBox::minimum_image`],
//! [`LeesEdwardsBox::image_shift`] and [`LeesEdwardsBox::image_velocity`], so
//! the rule cannot drift between them.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A sheared periodic box at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LeesEdwardsBox {
    /// Box side along x (flow direction), length units.
    pub lx: f64,
    /// Box side along y (gradient direction), length units.
    pub ly: f64,
    /// Box side along z (vorticity direction), length units.
    pub lz: f64,
    /// x displacement of the image above (at `y + ly`), length units, kept in
    /// `[-lx/2, lx/2)`.
    pub offset: f64,
    /// Imposed shear rate `d v_x / d y`, 1/time units.
    pub shear_rate: f64,
}

/// Where the minimum image of a separation lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Image {
    /// The separation `r_i - image(r_j)`, length units.
    pub d: DVec3,
    /// Which y image of `j` was taken: `+1` the copy above (`y_j + ly`), `-1`
    /// the copy below, `0` the primary box.
    pub shift: i32,
}

impl LeesEdwardsBox {
    /// A box with no shear and no offset.
    pub fn cubic(side: f64) -> Self {
        Self {
            lx: side,
            ly: side,
            lz: side,
            offset: 0.0,
            shear_rate: 0.0,
        }
    }

    /// A box of sides `sides` (x, y, z), length units, with no shear and no
    /// offset.
    pub fn with_sides(sides: DVec3) -> Self {
        Self {
            lx: sides.x,
            ly: sides.y,
            lz: sides.z,
            offset: 0.0,
            shear_rate: 0.0,
        }
    }

    /// Box volume, length^3.
    pub fn volume(&self) -> f64 {
        self.lx * self.ly * self.lz
    }

    /// The offset the image above has accumulated after shearing for `time`
    /// (time units) from an unshifted start: `shear_rate * ly * time`, folded
    /// into `[-lx/2, lx/2)`. Computed from the time rather than accumulated
    /// step by step, so it carries no round-off history and a resumed run gets
    /// exactly the same value.
    pub fn offset_after(&self, time: f64) -> f64 {
        wrap_centered(self.shear_rate * self.ly * time, self.lx)
    }

    /// The streaming velocity `shear_rate * (y - ly/2)` at height `y`.
    #[inline(always)]
    pub fn stream_velocity(&self, y: f64) -> f64 {
        self.shear_rate * (y - 0.5 * self.ly)
    }

    /// The x velocity an image `shift` copies above the primary box has
    /// relative to it: `shift * shear_rate * ly`.
    #[inline(always)]
    pub fn image_velocity(&self, shift: i32) -> f64 {
        f64::from(shift) * self.shear_rate * self.ly
    }

    /// The minimum image of the separation `d = r_i - r_j` of two points in
    /// the box. Valid when the true separation is below half of every box
    /// side, which the neighbour search guarantees; the result is exactly
    /// antisymmetric (swapping `i` and `j` negates it), so pair forces
    /// conserve momentum to round-off.
    #[inline(always)]
    pub fn minimum_image(&self, d: DVec3) -> Image {
        let DVec3 {
            x: mut dx,
            y: mut dy,
            z: mut dz,
        } = d;
        // Both points lie in the box, so |dy| < ly: one comparison decides the
        // image, with no rounding call (f64::round is a libm call on baseline
        // x86-64 and this sits in the pair loop).
        let shift = i32::from(dy > 0.5 * self.ly) - i32::from(dy < -0.5 * self.ly);
        let s = f64::from(shift);
        dy -= s * self.ly;
        // `j`'s image above sits at x_j + offset, so d_x loses `offset`.
        dx -= s * self.offset;
        // |dx| < 1.5 lx now (|offset| <= lx/2): one fold suffices.
        dx = fold_once(dx, self.lx);
        dz = fold_once(dz, self.lz);
        Image {
            d: DVec3::new(dx, dy, dz),
            shift,
        }
    }

    /// Bring a position back into the box after a move. Returns the folded
    /// position and how many times the point crossed `y = ly` upwards (minus
    /// the downward crossings): a particle that leaves through the top
    /// re-enters at the bottom shifted by `-offset` in x, and (under the
    /// boundary drive) loses `shear_rate * ly` of x velocity; the caller
    /// applies that with [`Self::image_velocity`].
    #[inline(always)]
    pub fn wrap(&self, p: DVec3) -> (DVec3, i32) {
        let DVec3 {
            mut x,
            mut y,
            mut z,
        } = p;
        let mut crossed = 0;
        // A loop rather than a floor: particles move far less than a box side
        // per step, so this runs once or not at all.
        while y >= self.ly {
            y -= self.ly;
            x -= self.offset;
            crossed += 1;
        }
        while y < 0.0 {
            y += self.ly;
            x += self.offset;
            crossed -= 1;
        }
        x = wrap_into(x, self.lx);
        z = wrap_into(z, self.lz);
        // y can round to exactly ly when y was a hair below zero.
        if y >= self.ly {
            y = 0.0;
        }
        (DVec3::new(x, y, z), crossed)
    }

    /// Where the image `(sx, sy, sz)` of a point lies relative to the point:
    /// `sy` copies up along y, each displaced by `offset` in x, plus `sx`
    /// box sides along x and `sz` along z. Length units.
    #[inline(always)]
    pub fn image_shift(&self, sx: i32, sy: i32, sz: i32) -> DVec3 {
        DVec3::new(
            f64::from(sy) * self.offset + f64::from(sx) * self.lx,
            f64::from(sy) * self.ly,
            f64::from(sz) * self.lz,
        )
    }

    /// The smallest box side, length units.
    pub fn min_side(&self) -> f64 {
        self.lx.min(self.ly).min(self.lz)
    }
}

/// Fold `d` into `[-l/2, l/2]` assuming `|d| < 1.5 l`.
#[inline(always)]
fn fold_once(d: f64, l: f64) -> f64 {
    if d > 0.5 * l {
        d - l
    } else if d < -0.5 * l {
        d + l
    } else {
        d
    }
}

/// Fold `x` into `[0, l)`.
#[inline(always)]
fn wrap_into(x: f64, l: f64) -> f64 {
    let mut x = x;
    if !(0.0..l).contains(&x) {
        x -= l * (x / l).floor();
        if x >= l {
            x = 0.0;
        }
    }
    x
}

/// Fold `x` into `[-l/2, l/2)`.
pub fn wrap_centered(x: f64, l: f64) -> f64 {
    let r = x - l * (x / l + 0.5).floor();
    if r >= 0.5 * l { r - l } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_point(rng: &mut Rng, b: &LeesEdwardsBox) -> DVec3 {
        rng.point(DVec3::ZERO, DVec3::new(b.lx, b.ly, b.lz))
    }

    fn sheared(offset: f64) -> LeesEdwardsBox {
        LeesEdwardsBox {
            lx: 10.0,
            ly: 8.0,
            lz: 6.0,
            offset,
            shear_rate: 0.5,
        }
    }

    #[test]
    fn crossing_the_top_reappears_shifted_at_the_bottom() {
        let b = sheared(2.5);
        let (p, crossed) = b.wrap(DVec3::new(3.0, 8.25, 1.0));
        assert_eq!(crossed, 1);
        assert!((p.x - 0.5).abs() < 1e-12);
        assert!((p.y - 0.25).abs() < 1e-12);
        assert_eq!(p.z, 1.0);
        // and through the bottom the other way, folding x across lx
        let (p, crossed) = b.wrap(DVec3::new(9.0, -0.5, 1.0));
        assert_eq!(crossed, -1);
        assert!((p.x - 1.5).abs() < 1e-12);
        assert!((p.y - 7.5).abs() < 1e-12);
        // the velocity kick that goes with a crossing
        assert_eq!(b.image_velocity(1), 0.5 * 8.0);
        assert_eq!(b.image_velocity(-1), -0.5 * 8.0);
    }

    #[test]
    fn minimum_image_is_the_nearest_of_all_images() {
        // Compare with an exhaustive search over image copies, for random
        // pairs and several offsets; distances agree to round-off (1e-12 of
        // a box side).
        let mut rng = Rng::new(11);
        for &offset in &[0.0, 1.3, -4.9, 4.99, 2.5] {
            let b = sheared(offset);
            for _ in 0..2000 {
                let ri = random_point(&mut rng, &b);
                let rj = random_point(&mut rng, &b);
                let im = b.minimum_image(ri - rj);
                let mut best = f64::INFINITY;
                for sy in -1..=1 {
                    for kx in -2..=2 {
                        for kz in -1..=1 {
                            let image = rj
                                + DVec3::new(
                                    f64::from(sy) * offset + f64::from(kx) * b.lx,
                                    f64::from(sy) * b.ly,
                                    f64::from(kz) * b.lz,
                                );
                            best = best.min(ri.distance_squared(image));
                        }
                    }
                }
                let got = im.d.length_squared();
                // Whenever some image lies within half the smallest side, it
                // is unique and the rule must find exactly it.
                if best < (0.5 * b.min_side()).powi(2) {
                    assert!(
                        (got - best).abs() <= 1e-12 * b.lx * b.lx,
                        "offset {offset}: {got} vs {best}"
                    );
                }
            }
        }
    }

    #[test]
    fn image_shift_is_what_wrap_undoes_and_minimum_image_takes() {
        // The image rule three ways: a point carried to its image (sx, sy,
        // sz) wraps back to itself having crossed sy times, and the minimum
        // image of a separation is the raw separation less the shift of the
        // image it names. Round-off of a few box sides' ulps: 1e-12 lx.
        let mut rng = Rng::new(23);
        for &offset in &[0.0, 1.3, -4.9, 4.99] {
            let b = sheared(offset);
            for k in 0..500 {
                let p = random_point(&mut rng, &b);
                let (sx, sy, sz) = (k % 3 - 1, (k / 3) % 3 - 1, (k / 9) % 3 - 1);
                let (back, crossed) = b.wrap(p + b.image_shift(sx, sy, sz));
                assert_eq!(crossed, sy);
                assert!(
                    (back - p).abs().max_element() < 1e-12 * b.lx,
                    "{p} came back as {back}"
                );
                let q = random_point(&mut rng, &b);
                let raw = p - q;
                let im = b.minimum_image(raw);
                let kx = ((raw.x - im.d.x - f64::from(im.shift) * offset) / b.lx).round();
                let kz = ((raw.z - im.d.z) / b.lz).round();
                let shift = b.image_shift(kx as i32, im.shift, kz as i32);
                assert!((raw - shift - im.d).abs().max_element() < 1e-12 * b.lx);
            }
        }
    }

    #[test]
    fn minimum_image_is_antisymmetric() {
        let mut rng = Rng::new(5);
        let b = sheared(-3.7);
        for _ in 0..10_000 {
            let ri = random_point(&mut rng, &b);
            let rj = random_point(&mut rng, &b);
            let a = b.minimum_image(ri - rj);
            let c = b.minimum_image(rj - ri);
            assert_eq!(a.shift, -c.shift);
            assert_eq!(a.d, -c.d);
        }
    }

    #[test]
    fn offset_is_folded_and_grows_with_time() {
        let b = sheared(0.0);
        assert!((b.offset_after(1.0) - 4.0).abs() < 1e-12);
        // 0.5 * 8 * 3 = 12 = 10 + 2
        assert!((b.offset_after(3.0) - 2.0).abs() < 1e-12);
        // 0.5 * 8 * 1.5 = 6 -> -4
        assert!((b.offset_after(1.5) + 4.0).abs() < 1e-12);
        for t in [0.0, 0.1, 7.3, 1e6 + 0.3] {
            let o = b.offset_after(t);
            assert!((-5.0..5.0).contains(&o), "{o}");
        }
    }

    #[test]
    fn stream_velocity_is_zero_at_the_centre_and_matches_the_images() {
        let b = sheared(0.0);
        assert_eq!(b.stream_velocity(4.0), 0.0);
        // the profile continued one box up equals the image's velocity
        let y = 1.7;
        let above = b.stream_velocity(y + b.ly);
        assert!((above - (b.stream_velocity(y) + b.image_velocity(1))).abs() < 1e-12);
    }
}
