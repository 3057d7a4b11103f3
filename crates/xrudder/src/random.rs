//! The one random-number front end: ChaCha8 streams seeded with
//! `SeedableRng::seed_from_u64(seed)` on a ChaCha stream per consumer (waves, current,
//! sensors), and 53-bit uniforms from them. Portable and bit-reproducible (`StdRng` is not).
//!
//! Two Gaussian transforms stay apart on purpose: the current's Gauss–Markov variation uses
//! Box–Muller with `std`'s `ln` on `u₁ = 1 − [0, 1)`, the sensors' [`Gaussian`] stream uses
//! Box–Muller with a portable `ln`, `sin`, `cos` on `u₁ = (0, 1]` and keeps both values of a
//! pair. Merging them would change every noise stream of every shipped scenario (the golden
//! outputs), so they are kept, each documented where it lives.
//!
//! [`Gaussian`]: crate::navigation::sensors::Gaussian

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// 2⁻⁵³.
const EPS53: f64 = 1.0 / 9_007_199_254_740_992.0;

/// The generator of one consumer: ChaCha8 seeded from `seed`, on ChaCha stream `stream`.
pub fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Uniform number in [0, 1) from the top 53 bits of one 64-bit output.
pub fn uniform_01(rng: &mut ChaCha8Rng) -> f64 {
    use rand::Rng;
    (rng.next_u64() >> 11) as f64 * EPS53
}

/// Uniform number in (0, 1] (so that its logarithm is finite) from the top 53 bits of one
/// 64-bit output.
pub fn uniform_0_1(rng: &mut ChaCha8Rng) -> f64 {
    use rand::Rng;
    ((rng.next_u64() >> 11) + 1) as f64 * EPS53
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_are_the_top_53_bits() {
        use rand::Rng;
        let mut a = stream(7, 3);
        let mut b = stream(7, 3);
        let x = b.next_u64() >> 11;
        assert_eq!(uniform_01(&mut a), x as f64 / 9_007_199_254_740_992.0);
        let y = b.next_u64() >> 11;
        assert_eq!(
            uniform_0_1(&mut a),
            (y + 1) as f64 / 9_007_199_254_740_992.0
        );
        // Streams of another seed or stream differ.
        assert_ne!(stream(7, 4).next_u64(), stream(7, 3).next_u64());
        assert_ne!(stream(8, 3).next_u64(), stream(7, 3).next_u64());
    }
}
