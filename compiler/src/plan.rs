//! The plan types live in their own crate (`zerobot-plan`), which the runtime depends on instead
//! of the compiler; the compiler names them here as it always has.

pub use zerobot_plan::*;
