//! Sampling a campaign's factors: distributions by their inverse CDF (so that a Latin
//! hypercube's stratified uniforms and a random sample's uniforms go through the same
//! function), the standard normal's CDF and quantile, Latin-hypercube permutations and the
//! Cholesky factor of a covariance.
//!
//! The normal quantile is Acklam's rational approximation (relative error below 1.2e-9)
//! refined by one Halley step on `libm::erfc`, which brings it to the double-precision
//! error of erfc; no well-kept crate offers it without a large dependency (statrs pulls a
//! second nalgebra), so it is written here and tested against SciPy's `norm.ppf`.

use rand_chacha::ChaCha8Rng;

use crate::random::{stream, uniform_01};

/// A factor's distribution, in the factor's own values (before its perturbation is applied).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Uniform on [low, high].
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
    },
    /// Normal truncated to [low, high].
    TruncatedNormal {
        /// Mean of the untruncated normal.
        mean: f64,
        /// Its standard deviation.
        sd: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
}

impl Distribution {
    /// The value at cumulative probability `u` ∈ (0, 1).
    pub fn quantile(&self, u: f64) -> f64 {
        let u = u.clamp(1e-300, 1.0 - f64::EPSILON / 2.0);
        match *self {
            Distribution::Uniform { low, high } => low + (high - low) * u,
            Distribution::Normal { mean, sd } => mean + sd * normal_quantile(u),
            Distribution::TruncatedNormal {
                mean,
                sd,
                low,
                high,
            } => {
                let a = normal_cdf((low - mean) / sd);
                let b = normal_cdf((high - mean) / sd);
                (mean + sd * normal_quantile(a + u * (b - a))).clamp(low, high)
            }
        }
    }

    /// The probability mass a truncated normal keeps (1 for the others).
    pub fn kept_mass(&self) -> f64 {
        match *self {
            Distribution::TruncatedNormal {
                mean,
                sd,
                low,
                high,
            } => normal_cdf((high - mean) / sd) - normal_cdf((low - mean) / sd),
            _ => 1.0,
        }
    }
}

/// Φ(x), the standard normal CDF.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Φ⁻¹(p) for p ∈ (0, 1): Acklam's approximation and one Halley step.
pub fn normal_quantile(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    // The upper half by symmetry: 1 − p is exact there (Sterbenz), and the lower tail's
    // refinement works on Φ(x) far from 1, where it keeps its relative precision.
    if p > 0.5 {
        return -normal_quantile(1.0 - p);
    }
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.02425;
    let x = if p < P_LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - P_LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // One Halley step on e = Φ(x) − p.
    let e = normal_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (x * x / 2.0).exp();
    x - u / (1.0 + x * u / 2.0)
}

/// The ChaCha stream of sample `s` of a campaign seeded `seed` (its random uniforms).
pub fn sample_stream(seed: u64, s: u64) -> ChaCha8Rng {
    stream(seed, s)
}

/// A uniform in (0, 1) (the open interval: a quantile at 0 or 1 is infinite).
pub fn open_uniform(rng: &mut ChaCha8Rng) -> f64 {
    loop {
        let u = uniform_01(rng);
        if u > 0.0 {
            return u;
        }
    }
}

/// The Latin-hypercube permutation of column `column` for `n` samples: a Fisher–Yates
/// shuffle of 0..n on its own stream (stream numbers from 2⁶³ up, apart from the samples').
pub fn lhs_permutation(seed: u64, column: usize, n: usize) -> Vec<u32> {
    let mut rng = stream(seed, (1u64 << 63) + column as u64);
    let mut p: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        let j = ((uniform_01(&mut rng) * (i + 1) as f64) as usize).min(i);
        p.swap(i, j);
    }
    p
}

/// The lower Cholesky factor L of a symmetric positive-definite `c` (L Lᵀ = c), or `None`
/// when `c` is not (within a relative 1e-12 of its diagonal) positive definite.
pub fn cholesky(c: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = c.len();
    let mut l = vec![vec![0.0; n]; n];
    let scale = (0..n).map(|i| c[i][i].abs()).fold(0.0, f64::max);
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = c[i][i] - s;
                if d.is_nan() || d <= 1e-12 * scale {
                    return None;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (c[i][j] - s) / l[j][j];
            }
        }
    }
    Some(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SciPy 1.17.1 `scipy.stats.norm.ppf(p)`, printed with `repr` (made with
    /// `python3 -c "from scipy.stats import norm; [print(repr(p), repr(norm.ppf(p))) for p in
    /// [1e-10, 0.001, 0.02, 0.25, 0.5, 0.9, 0.999999]]"` in a venv with scipy from PyPI).
    const PPF: [(f64, f64); 7] = [
        (1e-10, -6.361340902404056),
        (0.001, -3.090232306167813),
        (0.02, -2.053748910631823),
        (0.25, -0.6744897501960817),
        (0.5, 0.0),
        (0.9, 1.2815515655446004),
        (0.999999, 4.753424308817087),
    ];

    #[test]
    fn normal_quantile_matches_scipy() {
        for (p, x) in PPF {
            let y = normal_quantile(p);
            // Measured: at most 2.2e-16 relative (p = 0.02), i.e. one ulp.
            assert!(
                (y - x).abs() <= 1e-14 * x.abs().max(1.0),
                "ppf({p}) = {y}, scipy {x}"
            );
        }
    }

    #[test]
    fn truncated_normal_stays_in_its_window_and_uniform_is_linear() {
        let d = Distribution::TruncatedNormal {
            mean: 0.0,
            sd: 1.0,
            low: -0.5,
            high: 2.0,
        };
        for k in 1..100 {
            let x = d.quantile(k as f64 / 100.0);
            assert!((-0.5..=2.0).contains(&x));
        }
        // The median of the window: Φ⁻¹(a + (b − a)/2), a = Φ(−0.5), b = Φ(2).
        let (a, b) = (normal_cdf(-0.5), normal_cdf(2.0));
        assert_eq!(d.quantile(0.5), normal_quantile(a + 0.5 * (b - a)));
        let u = Distribution::Uniform {
            low: 2.0,
            high: 4.0,
        };
        assert_eq!(u.quantile(0.25), 2.5);
    }

    #[test]
    fn lhs_permutation_is_a_permutation_and_reproducible() {
        let p = lhs_permutation(7, 3, 50);
        let mut s = p.clone();
        s.sort_unstable();
        assert_eq!(s, (0..50).collect::<Vec<u32>>());
        assert_eq!(p, lhs_permutation(7, 3, 50));
        assert_ne!(p, lhs_permutation(7, 4, 50));
    }

    #[test]
    fn cholesky_factors_and_refuses_singular() {
        let c = vec![vec![4.0, 2.0], vec![2.0, 3.0]];
        let l = cholesky(&c).unwrap();
        assert_eq!(l[0][0], 2.0);
        assert_eq!(l[1][0], 1.0);
        assert!((l[1][1] - 2f64.sqrt()).abs() < 1e-15);
        assert!(cholesky(&[vec![1.0, 1.0], vec![1.0, 1.0]]).is_none());
        assert!(cholesky(&[vec![1.0, 2.0], vec![2.0, 1.0]]).is_none());
    }
}
