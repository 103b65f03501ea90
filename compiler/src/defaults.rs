//! Every default the lowering resolves lives in the plan crate (`zerobot_plan::defaults`): the
//! runtime falls back on the same values where a plan leaves a choice open.

pub use zerobot_plan::defaults::*;
