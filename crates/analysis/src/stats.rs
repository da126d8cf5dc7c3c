//! Time-series statistics for steady states: where the transient ends, and
//! honest error bars on the mean of a correlated series.
//!
//! **Transient.** MSER (the marginal standard error rule, White 1997): the
//! truncation `d` that minimises `sum_{k>=d} (x_k - mean_d)^2 / (n - d)^2`,
//! i.e. the squared standard error of the retained mean as if samples were
//! independent. It trades bias (keeping transient) against variance
//! (keeping too little); truncations past half the series are not allowed,
//! and a run whose rule wants one is reported as not steady.
//!
//! **Error of the mean.** Blocks of `b` consecutive samples, with `b` set
//! from the integrated autocorrelation time: `b = ceil(10 tau_int)`, where
//! `tau_int = 1/2 + sum_{t=1}^{M} rho(t)` with Sokal's automatic window (the
//! smallest `M >= 5 tau_int(M)`). Block means `b >> tau_int` apart are nearly
//! independent, so `std(block means) / sqrt(blocks)` estimates the standard
//! error of the mean. Their residual correlation biases it low by about
//! `tau_int / b`: for an AR(1) series blocks of `4 tau_int` gave errors 13 %
//! low, blocks of `10 tau_int` 3 % (tested). With fewer than 8 blocks the
//! error is marked unreliable.

/// Block length in units of the integrated autocorrelation time.
const BLOCK_TAUS: f64 = 10.0;

/// Mean of a slice (0 for an empty one).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// The MSER truncation point of `x` (samples to discard), searched over the
/// first half.
pub fn mser(x: &[f64]) -> usize {
    let n = x.len();
    if n < 4 {
        return 0;
    }
    // suffix sums let every candidate be scored in O(1)
    let mut s1 = vec![0.0; n + 1];
    let mut s2 = vec![0.0; n + 1];
    for k in (0..n).rev() {
        s1[k] = s1[k + 1] + x[k];
        s2[k] = s2[k + 1] + x[k] * x[k];
    }
    let mut best = (f64::INFINITY, 0);
    for d in 0..=n / 2 {
        let m = (n - d) as f64;
        let ss = s2[d] - s1[d] * s1[d] / m;
        let score = ss.max(0.0) / (m * m);
        if score < best.0 {
            best = (score, d);
        }
    }
    best.1
}

/// The integrated autocorrelation time of `x`, in samples, with Sokal's
/// window; at least 0.5 (uncorrelated samples).
pub fn tau_int(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 4 {
        return 0.5;
    }
    let m = mean(x);
    let var: f64 = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64;
    if var <= 0.0 {
        return 0.5;
    }
    let mut tau = 0.5;
    for t in 1..n / 2 {
        let c: f64 = (0..n - t).map(|k| (x[k] - m) * (x[k + t] - m)).sum::<f64>() / n as f64;
        tau += c / var;
        if t as f64 >= 5.0 * tau {
            break;
        }
    }
    tau.max(0.5)
}

/// A mean with its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The mean.
    pub mean: f64,
    /// Its standard error (block averaging).
    pub err: f64,
    /// Block size used, samples.
    pub block: usize,
    /// Number of blocks.
    pub blocks: usize,
}

impl Estimate {
    /// Whether there were enough blocks (8) for the error to be trusted.
    pub fn reliable(&self) -> bool {
        self.blocks >= 8
    }
}

/// Block means of `x` with block size `b` (a trailing partial block is
/// dropped).
pub fn block_means(x: &[f64], b: usize) -> Vec<f64> {
    x.chunks_exact(b.max(1)).map(mean).collect()
}

/// The mean of `x` with its block-averaging standard error, the block size
/// set from the autocorrelation time of `x`. A series too short for 8 such
/// blocks gets the error `sqrt(var 2 tau_int / n)` instead (the same
/// quantity, estimated from the autocorrelation directly), marked
/// unreliable through its block count.
pub fn estimate(x: &[f64]) -> Estimate {
    let tau = tau_int(x);
    let b = ((BLOCK_TAUS * tau).ceil() as usize).max(1);
    let mut e = estimate_with_block(x, b);
    if e.blocks < 8 {
        let m = e.mean;
        let n = x.len().max(1) as f64;
        let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n;
        e.err = (var * 2.0 * tau / n).sqrt();
    }
    e
}

/// The standard error of the mean of independent values (NaN for fewer
/// than two).
fn standard_error(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 2 {
        return f64::NAN;
    }
    let m = mean(values);
    (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64 / n as f64).sqrt()
}

/// As [`estimate`] with a given block size.
pub fn estimate_with_block(x: &[f64], b: usize) -> Estimate {
    let blocks = block_means(x, b);
    let nb = blocks.len();
    let m = mean(x);
    let err = standard_error(&blocks);
    Estimate {
        mean: m,
        err,
        block: b,
        blocks: nb,
    }
}

/// The ratio of the means of `num` and `den` with a block error (block size
/// from the autocorrelation of both): the standard error of the per-block
/// ratios; for short series, the relative errors of the two means added in
/// quadrature (conservative when they are positively correlated, as shear
/// stress and pressure are).
pub fn ratio(num: &[f64], den: &[f64]) -> Estimate {
    let (en, ed) = (estimate(num), estimate(den));
    if en.blocks < 8 || ed.blocks < 8 {
        let r = en.mean / ed.mean;
        let err = r.abs() * ((en.err / en.mean).powi(2) + (ed.err / ed.mean).powi(2)).sqrt();
        return Estimate {
            mean: r,
            err,
            block: en.block.max(ed.block),
            blocks: en.blocks.min(ed.blocks),
        };
    }
    let b = (BLOCK_TAUS * tau_int(num).max(tau_int(den)))
        .ceil()
        .max(1.0) as usize;
    let (bn, bd) = (block_means(num, b), block_means(den, b));
    let r: Vec<f64> = bn.iter().zip(&bd).map(|(a, c)| a / c).collect();
    let nb = r.len();
    let m = mean(num) / mean(den);
    let err = standard_error(&r);
    Estimate {
        mean: m,
        err,
        block: b,
        blocks: nb,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::rng::Rng;

    /// An AR(1) series x_k = a x_{k-1} + e_k with unit-variance noise: its
    /// variance is 1/(1-a^2), its integrated autocorrelation time
    /// (1+a)/(2(1-a)), and the variance of the mean of n samples
    /// var * 2 tau / n to leading order.
    fn ar1(a: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = Rng::new(seed);
        let mut x = Vec::with_capacity(n);
        let mut v = rng.normal() / (1.0 - a * a).sqrt();
        for _ in 0..n {
            v = a * v + rng.normal();
            x.push(v);
        }
        x
    }

    #[test]
    fn autocorrelation_time_of_ar1() {
        for a in [0.0, 0.5, 0.9] {
            let x = ar1(a, 200_000, 3);
            let expect = (1.0 + a) / (2.0 * (1.0 - a));
            // Sokal's estimator is biased low by the window truncation and
            // has a relative noise of about sqrt(2 (2M+1) / n) ~ 3 %; 10 %
            assert!(
                (tau_int(&x) / expect - 1.0).abs() < 0.1,
                "a {a}: {} vs {expect}",
                tau_int(&x)
            );
        }
    }

    #[test]
    fn block_error_matches_the_known_variance_of_the_mean() {
        // Over 400 independent series, the spread of the means is the true
        // standard error; the block estimate must agree on average and the
        // true mean (0) must fall within 2 estimated errors about 95 % of
        // the time.
        let (a, n) = (0.8, 4000);
        let var = 1.0 / (1.0 - a * a);
        let tau = (1.0 + a) / (2.0 * (1.0 - a));
        let true_err = (var * 2.0 * tau / n as f64).sqrt();
        let mut errs = Vec::new();
        let mut covered = 0;
        for seed in 0..400 {
            let e = estimate(&ar1(a, n, seed));
            assert!(e.reliable());
            errs.push(e.err);
            if e.mean.abs() < 2.0 * e.err {
                covered += 1;
            }
        }
        let mean_err = mean(&errs);
        // block estimates of the error scatter by ~1/sqrt(2 blocks) each,
        // so their average over 400 series is good to about 1 %; the blocks'
        // residual correlation biases it low by ~3 % and Sokal's window
        // underestimates tau a little more: 8 % bounds both
        assert!(
            (mean_err / true_err - 1.0).abs() < 0.08,
            "{mean_err} vs {true_err}"
        );
        // binomial(400, 0.95) has a standard deviation of 4.4: 360 is 4.5 of them below
        assert!(covered > 360, "coverage {covered}/400");
    }

    #[test]
    fn mser_finds_the_end_of_a_transient() {
        // an exponential relaxation from 10 to 0 over ~100 samples, then
        // noise: the cut lands past the relaxation, far before the end
        let mut rng = Rng::new(1);
        let x: Vec<f64> = (0..2000)
            .map(|k| 10.0 * (-(k as f64) / 30.0).exp() + 0.3 * rng.normal())
            .collect();
        let d = mser(&x);
        assert!((100..400).contains(&d), "cut at {d}");
        // stationary noise: nothing to cut (or almost)
        let y: Vec<f64> = (0..2000).map(|_| rng.normal()).collect();
        assert!(mser(&y) < 200, "cut {}", mser(&y));
    }

    #[test]
    fn ratio_of_means() {
        let num = vec![2.0; 100];
        let den = vec![4.0; 100];
        let r = ratio(&num, &den);
        assert_eq!(r.mean, 0.5);
        assert_eq!(r.err, 0.0);
    }
}
