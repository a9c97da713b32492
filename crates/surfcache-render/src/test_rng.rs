//! The small deterministic generator the crate's tests draw their random
//! cases from (xorshift64: the same seed, the same cases, on any machine).

/// Xorshift64; the seed must not be 0.
pub(crate) struct Rng(pub u64);

impl Rng {
    /// The next 64 bits.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// A value in `lo..=hi`, in a million steps.
    pub fn f(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * (self.next() % 1_000_001) as f32 / 1e6
    }

    /// A value in `0.0..1.0`, in a million steps.
    pub fn unit(&mut self) -> f64 {
        (self.next() % 1_000_000) as f64 / 1e6
    }
}
