//! The seeded generator is the plan crate's (`zerobot_plan::rng`): the runtime draws from the same one.

pub use zerobot_plan::rng::*;
