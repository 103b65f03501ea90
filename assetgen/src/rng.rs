//! The seeded generator (SplitMix64, the plan crate's): fixed output for a fixed seed, forever,
//! with no dependency whose stream might change between releases.

/// The plan crate's SplitMix64, with the draws the asset generator has always made from it (its
/// normal draw is its own: the committed assets depend on it).
pub struct SplitMix64(zerobot_compiler::plan::rng::SplitMix64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(zerobot_compiler::plan::rng::SplitMix64::new(seed))
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0.next_f64()
    }

    /// Standard normal (Box–Muller; draws exactly two uniforms).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// FNV-1a, to derive a stable seed from a name.
pub fn seed_from_name(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}
