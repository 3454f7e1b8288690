//! SplitMix64 (Steele, Lea, Flood 2014): a 64-bit state advanced by the golden-ratio
//! constant and a bijective finalizer. Tiny, well mixed and fixed forever (no crate
//! version can change its stream), so a seed always gives the same test mesh,
//! perturbation or METIS ordering on every platform. Not for cryptography.
//!
//! ```
//! use cpmesh_rng::SplitMix64;
//! let mut a = SplitMix64(7);
//! let mut b = SplitMix64(7);
//! assert_eq!(a.next_u64(), b.next_u64());
//! let x = a.symmetric();
//! assert!((-1.0..1.0).contains(&x));
//! assert!(a.below(10) < 10);
//! // The published first output for seed 0.
//! assert_eq!(SplitMix64(0).next_u64(), 0xE220_A839_7B1D_CDAF);
//! ```

/// The generator; the field is its state (the seed before the first call).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The state's increment: 2⁶⁴ / φ, odd, so the state visits every value once.
    pub const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(Self::GAMMA);
        Self::finalize(self.0)
    }

    /// The finalizer: a bijection of u64 that mixes every input bit into every output
    /// bit (a good hash of an integer).
    pub fn finalize(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A hash of `z`: the first output of a generator seeded with it.
    pub fn mix(z: u64) -> u64 {
        Self(z).next_u64()
    }

    /// Uniform in [-1, 1) with 52 random bits.
    pub fn symmetric(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// In `0..n` (`n > 0`), by modulo: the bias, below n / 2⁶⁴, does not matter for
    /// test inputs.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}
