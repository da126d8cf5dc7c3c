//! The simulator's random numbers: xoshiro256** seeded through SplitMix64.
//!
//! We own the generator (a dozen lines) rather than depend on `rand`, so a
//! seed gives the same packing across dependency upgrades: `rand` reserves the
//! right to change its distributions between versions, which would silently
//! break "same config and seed, same trajectory".

use glam::DVec3;

/// A small, fast, statistically strong generator (Blackman and Vigna 2018).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator whose whole stream is determined by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        let mut next = || {
            sm = sm.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = sm;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Self {
            s: [next(), next(), next(), next()],
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1), with the 53 bits an f64 can hold.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A point uniform in the box `[lo, hi)`, component by component, drawn
    /// in the order x, y, z (so `point(ZERO, splat(l))` gives what three
    /// calls of `range(0.0, l)` give).
    pub fn point(&mut self, lo: DVec3, hi: DVec3) -> DVec3 {
        let x = self.range(lo.x, hi.x);
        let y = self.range(lo.y, hi.y);
        let z = self.range(lo.z, hi.z);
        DVec3::new(x, y, z)
    }

    /// A standard normal deviate (Box-Muller; one of the pair is discarded,
    /// which keeps the state small and costs nothing that matters here).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // in (0, 1]: the log stays finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_other_seed_other_stream() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let sa: Vec<u64> = (0..16).map(|_| a.next_u64()).collect();
        let sb: Vec<u64> = (0..16).map(|_| b.next_u64()).collect();
        let sc: Vec<u64> = (0..16).map(|_| c.next_u64()).collect();
        assert_eq!(sa, sb);
        assert_ne!(sa, sc);
    }

    #[test]
    fn uniform_moments_match_the_distribution() {
        // Mean 1/2 and variance 1/12 of U(0,1): with 1e6 draws the standard
        // error of the mean is sqrt(1/12/1e6) = 2.9e-4, so 2e-3 is about
        // seven standard errors and the test cannot fail by chance.
        let mut r = Rng::new(42);
        let n = 1_000_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            s += u;
            s2 += u * u;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!((mean - 0.5).abs() < 2e-3, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "variance {var}");
    }

    #[test]
    fn normal_has_unit_variance() {
        // Standard error of the variance estimate is sqrt(2/n) = 1.4e-3 for
        // n = 1e6; 1e-2 is seven of them.
        let mut r = Rng::new(3);
        let n = 1_000_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let g = r.normal();
            s += g;
            s2 += g * g;
        }
        let mean = s / n as f64;
        assert!(mean.abs() < 1e-2, "mean {mean}");
        assert!((s2 / n as f64 - 1.0).abs() < 1e-2);
    }
}
