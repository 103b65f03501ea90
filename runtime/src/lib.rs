//! The zerobot runtime: parallel rapier3d environments built from the plan.
//!
//! - [`world`]: the scene built once from a plan variant, one rapier world per env.
//! - [`gripper`]: the floating parallel-jaw gripper (kinematic palm, motor-driven fingers).
//! - [`articulation`]: articulated objects from URDF (the tracked joint and link).
//! - [`deploy`]: the trained policy as a controller of one robot (`zerobot act`).
//! - [`env`] and [`vec_env`]: the env API (reset, step, teleport, snapshot/restore).
//! - [`state`]: the state vector in the plan's observation order.
//! - [`reward`]: goal flow and the success criteria.
//! - [`bench`]: simulation throughput.
//! - [`memory`]: what a run will need in memory, checked before it allocates.
//! - [`onnx`]: the trained networks as ONNX graphs, for deployment.
//! - [`render`]: ray-cast pictures of a scene from the task's camera.
//! - [`scripted`]: a scripted pushing policy for smoke runs.
//! - [`video`]: frames of rollouts (a few envs, every contact and step) for videos.
//! - [`transfer`]: the real-object stand-in: physics of one mesh, perception through another.
//!
//! Frames and units follow the plan: z-up world, metres, seconds, kilograms, radians;
//! quaternions in state vectors are `[w, x, y, z]`. Poses in this API are rapier's
//! ([`Pose`], glam, f32).

pub mod articulation;
pub mod bench;
pub mod contact;
pub mod deploy;
pub mod env;
pub mod error;
pub mod gripper;
pub mod learn;
pub mod math;
pub mod memory;
pub mod mjcf;
pub mod onnx;
pub mod render;
pub mod reward;
pub mod scripted;
pub mod shapes;
pub mod state;
pub mod transfer;
pub mod urdf;
pub mod vec_env;
pub mod video;
pub mod world;

pub use bench::{BenchError, BenchResult, bench_sim};
pub use env::{Action, Snapshot};
pub use error::{BuildError, EnvError};
pub use rapier3d::math::{Pose, Rotation, Vector};
pub use state::State;
pub use vec_env::{StepInfo, StepResult, VecEnv};
pub use world::EnvConfig;
