//! Learning from scratch: PPO in burn with the contact action space.
//!
//! - [`net`]: the policy and value networks.
//! - [`ppo`]: GAE, the clipped-surrogate update.
//! - [`normalize`]: running observation normalisation and reward scaling.
//! - [`select`]: contact selection from candidate values.
//! - [`episodes`]: episodes with contact selection, teleport and residual actions.
//! - [`train`]: the PPO trainer, metrics rows, checkpoints and resume.
//! - [`run_loop`]: the one training loop every trainer runs in.
//! - [`eval`]: evaluation with the paper's protocol.
//! - [`cem`]: the TrajOpt-Rew baseline, CEM over an open-loop action sequence.

pub mod cem;
pub mod episodes;
pub mod eval;
pub mod net;
pub mod normalize;
pub mod ppo;
pub mod run_loop;
pub mod select;
pub mod train;
