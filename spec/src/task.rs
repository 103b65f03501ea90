//! The top level of a task file.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::articulation::ArticulationSpec;
use crate::baseline::Baseline;
use crate::goal::{GoalSpec, StageSpec};
use crate::object::ObjectSpec;
use crate::scene::{RobotSpec, SceneSpec};
use crate::span::Sp;
use crate::training::{RandomizeSpec, SimSpec, TrainingSpec};

/// The task format version this build reads.
pub const FORMAT_VERSION: u32 = 1;

/// A zerobot task: one object seen in one RGB-D view, the pose to move it to, and how to learn
/// it. Units are metres, seconds, kilograms and (where a key says so) degrees; the world is z-up.
/// Paths are relative to the task file.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "zerobot task")]
pub struct TaskFile {
    /// Task format version. This build reads version 1.
    pub version: Sp<u32>,
    /// Identifier of the task: lowercase letters, digits and `_` (e.g. `slide_bowl`).
    pub name: Sp<String>,
    /// One sentence for people.
    #[serde(default)]
    pub description: Option<String>,
    /// The object to manipulate.
    pub object: ObjectSpec,
    /// The static background. Default: nothing but the table (a 1.2 × 1.0 m box whose top is
    /// z = 0, centred at x = 0.5).
    #[serde(default)]
    pub scene: Option<SceneSpec>,
    /// The gripper. Default: the built-in Franka-hand-like parallel gripper.
    #[serde(default)]
    pub robot: Option<RobotSpec>,
    /// The goal pose relative to the object's initial pose, and the success region.
    pub goal: GoalSpec,
    /// Ordered stages; each names the contact types it may sample. One stage for single-contact
    /// tasks; MultiStageBook pushes, then grasps.
    pub stages: Sp<Vec<StageSpec>>,
    /// An articulated object (URDF, tracked joint and link).
    #[serde(default)]
    pub articulation: Option<ArticulationSpec>,
    /// Initial-pose randomisation at reset.
    #[serde(default)]
    pub randomize: Option<RandomizeSpec>,
    /// Physics and control rates.
    #[serde(default)]
    pub sim: Option<SimSpec>,
    /// Training budget and hyperparameters.
    #[serde(default)]
    pub training: Option<TrainingSpec>,
    /// Baselines to compare against (each must apply to the task).
    #[serde(default)]
    pub baselines: Option<Sp<Vec<Sp<Baseline>>>>,
}
