//! `goal:` and `stages:` — what success is, and which contacts each stage may use.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::pose::PoseSpec;
use crate::span::Sp;

/// The object's goal pose relative to its initial pose, and the success region.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// The goal relative to the initial pose, both in the world frame: the goal position is the
    /// initial position plus `position`; the goal rotation is the rotation applied after the
    /// initial one, about world axes through the object's origin (R_goal = R_rel · R_initial).
    /// With a randomised initial pose the goal moves with it.
    pub relative_pose: PoseSpec,
    /// When an episode counts as a success: every criterion given must hold. Give at least one.
    pub success: Sp<SuccessSpec>,
}

/// The success region. All criteria given must hold at the same time.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SuccessSpec {
    /// The object's origin within this distance of the goal position, metres.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub position_tolerance: Option<Sp<f64>>,
    /// The object's rotation within this angle of the goal rotation, degrees.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub rotation_tolerance_deg: Option<Sp<f64>>,
    /// The mean goal-flow norm over the object's surface points below this, metres (HACMan
    /// uses 0.03).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub mean_flow_below: Option<Sp<f64>>,
    /// The object's centre of mass raised by at least this above its initial height, metres
    /// (MultiStageBook: just grasping is not enough).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub com_raised_at_least: Option<Sp<f64>>,
    /// The articulation's revolute joint opened to at least this angle, degrees.
    #[serde(default)]
    pub joint_at_least_deg: Option<Sp<f64>>,
    /// The articulation's prismatic joint extended to at least this, metres.
    #[serde(default)]
    pub joint_at_least_m: Option<Sp<f64>>,
}

/// The kinds of contact the contact action space may sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ContactType {
    /// Closed gripper approaching along the inward surface normal.
    Push,
    /// Open gripper whose closing axis spans the object at the contact point.
    Grasp,
}

impl ContactType {
    pub const fn as_str(self) -> &'static str {
        match self {
            ContactType::Push => "push",
            ContactType::Grasp => "grasp",
        }
    }
}

/// One stage: a contact of an allowed type, then the policy acts for `policy_steps`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Unique name of the stage (e.g. `nudge`).
    pub name: Sp<String>,
    /// The contact types this stage may sample: one or more of `push`, `grasp`.
    pub contacts: Sp<Vec<Sp<ContactType>>>,
    /// Policy steps (control steps) after the contact, 1 to 100000. Default 10.
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    pub policy_steps: Option<Sp<u32>>,
}
