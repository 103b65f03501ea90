//! The paper's state vector, laid out in the plan's `train.observation` order.

use rapier3d::math::{Pose, Rotation, Vector};
use zerobot_plan::ObservationPart;

use crate::error::BuildError;
use crate::math::quat_wxyz;

/// A state vector: the concatenation of the plan's observation parts.
pub type State = Vec<f32>;

/// One part of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    ObjectPosition,
    ObjectQuat,
    LeftFingerPosition,
    RightFingerPosition,
    GripperQuat,
    GripperClosed,
    GoalPosition,
    GoalQuat,
    JointPosition,
    TrackedLinkPosition,
    TrackedLinkQuat,
}

impl Part {
    /// The part named `name` in the plan, and its size (the plan crate's table).
    fn from_name(name: &str) -> Option<(Part, u32)> {
        let part = match name {
            "object_position" => Part::ObjectPosition,
            "object_quat_wxyz" => Part::ObjectQuat,
            "left_finger_position" => Part::LeftFingerPosition,
            "right_finger_position" => Part::RightFingerPosition,
            "gripper_quat_wxyz" => Part::GripperQuat,
            "gripper_closed" => Part::GripperClosed,
            "goal_position" => Part::GoalPosition,
            "goal_quat_wxyz" => Part::GoalQuat,
            "joint_position" => Part::JointPosition,
            "tracked_link_position" => Part::TrackedLinkPosition,
            "tracked_link_quat_wxyz" => Part::TrackedLinkQuat,
            _ => return None,
        };
        Some((part, zerobot_plan::observation_part_size(name)?))
    }
}

/// The plan's observation layout, checked once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateLayout {
    pub parts: Vec<Part>,
    pub len: usize,
}

impl StateLayout {
    pub fn new(observation: &[ObservationPart]) -> Result<StateLayout, BuildError> {
        let mut parts = Vec::with_capacity(observation.len());
        let mut len = 0;
        for part in observation {
            let (kind, size) = Part::from_name(&part.name).ok_or_else(|| {
                BuildError::Invalid(format!("unknown observation part `{}`", part.name))
            })?;
            if size != part.size {
                return Err(BuildError::Invalid(format!(
                    "observation part `{}` has size {}, the runtime writes {size}",
                    part.name, part.size
                )));
            }
            parts.push(kind);
            len += size as usize;
        }
        Ok(StateLayout { parts, len })
    }
}

/// The quantities a state vector is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateValues {
    pub world_from_object: Pose,
    pub left_finger: Vector,
    pub right_finger: Vector,
    pub gripper_rotation: Rotation,
    pub closed: bool,
    pub world_from_goal: Pose,
    pub joint: f32,
    pub world_from_tracked_link: Pose,
}

impl StateLayout {
    pub fn write(&self, values: &StateValues) -> State {
        let mut state = Vec::with_capacity(self.len);
        for part in &self.parts {
            match part {
                Part::ObjectPosition => {
                    state.extend_from_slice(&values.world_from_object.translation.to_array())
                }
                Part::ObjectQuat => {
                    state.extend_from_slice(&quat_wxyz(values.world_from_object.rotation))
                }
                Part::LeftFingerPosition => state.extend_from_slice(&values.left_finger.to_array()),
                Part::RightFingerPosition => {
                    state.extend_from_slice(&values.right_finger.to_array())
                }
                Part::GripperQuat => state.extend_from_slice(&quat_wxyz(values.gripper_rotation)),
                Part::GripperClosed => state.push(if values.closed { 1.0 } else { 0.0 }),
                Part::GoalPosition => {
                    state.extend_from_slice(&values.world_from_goal.translation.to_array())
                }
                Part::GoalQuat => {
                    state.extend_from_slice(&quat_wxyz(values.world_from_goal.rotation))
                }
                Part::JointPosition => state.push(values.joint),
                Part::TrackedLinkPosition => {
                    state.extend_from_slice(&values.world_from_tracked_link.translation.to_array())
                }
                Part::TrackedLinkQuat => {
                    state.extend_from_slice(&quat_wxyz(values.world_from_tracked_link.rotation))
                }
            }
        }
        state
    }
}
