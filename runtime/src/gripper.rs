//! The floating parallel-jaw gripper, modelled on the Franka hand: a palm and two fingers on
//! prismatic joints, read from a URDF (`builtin:franka_hand` ships with the crate; any URDF with a
//! root palm link and two prismatic finger joints under it works).
//!
//! The palm is a **kinematic, position-based** body. It follows the commanded end-effector pose
//! exactly and has infinite mass in contacts, so a push is as stiff as the real arm's and no
//! controller gain has to be tuned per object mass or time step. A PD-driven dynamic palm would
//! need gains high enough to beat contact forces, which at a 5 ms step makes it jitter against
//! the object or ring; gravity compensation would be one more thing to get right. The fingers are
//! **dynamic** bodies on prismatic impulse joints with a position motor whose force is capped at
//! `grip_force`: the squeeze is bounded, so a grasp holds by friction and does not explode
//! through the object, as a kinematic finger would.

use std::path::Path;

use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::*;
use zerobot_plan::GripperConfig;

use crate::error::BuildError;
use crate::urdf::{self, MeshUse, UrdfSource};
use crate::world::collider_mass_properties;

/// Collision group of the gripper's own bodies; they never collide with each other.
pub const GRIPPER_GROUP: Group = Group::GROUP_1;

/// Stiffness (N/m) and damping (N·s/m) of the finger position motors: force-based, so that the
/// cap at `grip_force` is a force in newtons. 5 mm of error already saturates 70 N.
pub const FINGER_STIFFNESS: f32 = 2.0e4;
pub const FINGER_DAMPING: f32 = 50.0;
/// How far past the closed limit the closing target goes: the motor keeps squeezing (at the force
/// cap) on an object instead of reaching its target and relaxing.
pub const SQUEEZE_OVERSHOOT: f32 = 0.01;
/// How far short of closed both fingers must have stopped, under a close command, for the
/// gripper to count as holding something ([`GripperModel::holds`]).
pub const HOLD_GAP: f32 = 1e-3;
/// The fingers' simulated mass, at least: a real finger's 20 g sit behind a stiff gearbox (its
/// reflected inertia is far larger), and rapier's soft contacts scale with the bodies' masses: at
/// 20 g a 70 N squeeze pushes a finger 1 cm into the object, at 200 g about 1 mm.
pub const MIN_FINGER_MASS: f32 = 0.2;

#[derive(Debug, Clone)]
pub struct FingerModel {
    /// The joint's frame at zero opening, in the palm frame (URDF joint origin).
    pub palm_from_joint: Pose,
    /// The opening direction in the joint frame (URDF axis, unit).
    pub axis: Vector,
    /// `[closed, open]` joint values (URDF limits), metres.
    pub limits: [f32; 2],
    pub shapes: Vec<(Pose, SharedShape)>,
    pub mass: f32,
    /// Each shape's mass properties (its share of `mass`), computed once.
    pub properties: Vec<MassProperties>,
    pub max_speed: f32,
}

/// The gripper as built from its URDF: shared, immutable, one per scene.
#[derive(Debug, Clone)]
pub struct GripperModel {
    pub palm_shapes: Vec<(Pose, SharedShape)>,
    /// Each palm shape's mass properties (unit density: the palm is kinematic), computed once.
    pub palm_properties: Vec<MassProperties>,
    /// `[left, right]`.
    pub fingers: [FingerModel; 2],
    /// The tool centre point in the palm frame: rotations of an action turn about it.
    pub palm_from_tcp: Pose,
    pub grip_force: f32,
    pub friction: f32,
}

/// Handles of one gripper in one world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperHandles {
    pub palm: RigidBodyHandle,
    pub fingers: [RigidBodyHandle; 2],
    pub joints: [ImpulseJointHandle; 2],
}

/// The commanded state of a gripper that the physics does not hold: the open/close command and
/// the finger motors' current (ramped) target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperCommand {
    pub closed: bool,
    pub finger_target: f32,
}

impl GripperModel {
    pub fn load(config: &GripperConfig, base_dir: &Path) -> Result<GripperModel, BuildError> {
        let source = urdf::read_urdf(&config.urdf, base_dir)?;
        Self::from_urdf(&source, config.grip_force as f32)
    }

    pub fn from_urdf(source: &UrdfSource, grip_force: f32) -> Result<GripperModel, BuildError> {
        let robot = &source.robot;
        let structure = |problem: String| BuildError::GripperStructure {
            path: source.name.clone(),
            problem,
        };
        let is_child = |name: &str| robot.joints.iter().any(|j| j.child.link == name);
        let palm = robot
            .links
            .iter()
            .find(|l| !is_child(&l.name))
            .ok_or_else(|| structure("has no root link".into()))?;
        let mut finger_joints: Vec<&urdf_rs::Joint> = robot
            .joints
            .iter()
            .filter(|j| {
                j.parent.link == palm.name && matches!(j.joint_type, urdf_rs::JointType::Prismatic)
            })
            .collect();
        if finger_joints.len() != 2 {
            return Err(structure(format!(
                "has {} prismatic joints under the palm `{}`",
                finger_joints.len(),
                palm.name
            )));
        }
        if finger_joints[1].name.contains("left") && !finger_joints[0].name.contains("left") {
            finger_joints.swap(0, 1);
        }
        let mut fingers = Vec::with_capacity(2);
        for joint in finger_joints {
            let link = robot
                .links
                .iter()
                .find(|l| l.name == joint.child.link)
                .ok_or_else(|| structure(format!("has no link `{}`", joint.child.link)))?;
            let shapes = urdf::link_shapes(link, &source.dir, MeshUse::ConvexComponents)?;
            if shapes.is_empty() {
                return Err(structure(format!(
                    "has no collision geometry on `{}`",
                    link.name
                )));
            }
            let (lower, upper) = (joint.limit.lower as f32, joint.limit.upper as f32);
            if !(lower.is_finite() && upper.is_finite() && upper > lower) {
                return Err(structure(format!(
                    "gives the joint `{}` no finite limits",
                    joint.name
                )));
            }
            let speed = joint.limit.velocity as f32;
            let mass = (link.inertial.mass.value as f32).max(MIN_FINGER_MASS);
            let piece_mass = mass / shapes.len() as f32;
            let properties = shapes
                .iter()
                .map(|(_, s)| collider_mass_properties(s, Some(piece_mass)))
                .collect();
            fingers.push(FingerModel {
                palm_from_joint: urdf::pose_from_origin(&joint.origin),
                axis: urdf::vector_from(&joint.axis.xyz)
                    .try_normalize()
                    .unwrap_or(Vector::Y),
                limits: [lower, upper],
                shapes,
                mass,
                properties,
                max_speed: if speed.is_finite() && speed > 0.0 {
                    speed
                } else {
                    0.2
                },
            });
        }
        let palm_from_tcp = robot
            .joints
            .iter()
            .find(|j| j.parent.link == palm.name && j.child.link.contains("tcp"))
            .map(|j| urdf::pose_from_origin(&j.origin))
            .unwrap_or_else(|| {
                let mid = (fingers[0].palm_from_joint.translation
                    + fingers[1].palm_from_joint.translation)
                    / 2.0;
                Pose::from_translation(mid)
            });
        let palm_shapes = urdf::link_shapes(palm, &source.dir, MeshUse::ConvexComponents)?;
        let [left, right]: [FingerModel; 2] = fingers
            .try_into()
            .map_err(|_| structure("lost a finger".into()))?;
        let palm_properties = palm_shapes
            .iter()
            .map(|(_, s)| collider_mass_properties(s, None))
            .collect();
        Ok(GripperModel {
            palm_shapes,
            palm_properties,
            fingers: [left, right],
            palm_from_tcp,
            grip_force,
            friction: 1.0,
        })
    }

    /// The fully open joint value (the smaller of the two fingers' upper limits).
    pub fn open_value(&self) -> f32 {
        self.fingers[0].limits[1].min(self.fingers[1].limits[1])
    }

    pub fn closed_value(&self) -> f32 {
        self.fingers[0].limits[0].max(self.fingers[1].limits[0])
    }

    /// Where a finger's link frame is when the palm is at `world_from_palm` and the joint at `q`.
    pub fn world_from_finger(&self, world_from_palm: &Pose, finger: usize, q: f32) -> Pose {
        let model = &self.fingers[finger];
        *world_from_palm * model.palm_from_joint * Pose::from_translation(model.axis * q)
    }

    /// Every collision shape of the gripper in the world, with the palm at `world_from_palm` and
    /// both fingers at `q`: what a teleport is checked with.
    pub fn world_shapes(&self, world_from_palm: &Pose, q: f32) -> Vec<(Pose, SharedShape)> {
        let mut shapes: Vec<(Pose, SharedShape)> = self
            .palm_shapes
            .iter()
            .map(|(p, s)| (*world_from_palm * *p, s.clone()))
            .collect();
        for finger in 0..2 {
            let world_from_finger = self.world_from_finger(world_from_palm, finger, q);
            shapes.extend(
                self.fingers[finger]
                    .shapes
                    .iter()
                    .map(|(p, s)| (world_from_finger * *p, s.clone())),
            );
        }
        shapes
    }

    fn groups() -> InteractionGroups {
        InteractionGroups::new(
            GRIPPER_GROUP,
            Group::ALL.difference(GRIPPER_GROUP),
            InteractionTestMode::And,
        )
    }

    /// Adds the gripper to `world` with its palm at `world_from_palm` and its fingers at `q`.
    pub fn insert(
        &self,
        world: &mut PhysicsWorld,
        world_from_palm: Pose,
        q: f32,
    ) -> GripperHandles {
        let palm =
            world.insert_body(RigidBodyBuilder::kinematic_position_based().pose(world_from_palm));
        for ((palm_from_shape, shape), props) in self.palm_shapes.iter().zip(&self.palm_properties)
        {
            world.insert_collider(
                ColliderBuilder::new(shape.clone())
                    .mass_properties(*props)
                    .position(*palm_from_shape)
                    .friction(self.friction)
                    .collision_groups(Self::groups()),
                Some(palm),
            );
        }
        let mut fingers = [palm; 2];
        let mut joints = Vec::with_capacity(2);
        for (i, model) in self.fingers.iter().enumerate() {
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(self.world_from_finger(&world_from_palm, i, q))
                    // A finger asleep under a motor whose target moves would never wake.
                    .can_sleep(false),
            );
            for ((finger_from_shape, shape), props) in model.shapes.iter().zip(&model.properties) {
                world.insert_collider(
                    ColliderBuilder::new(shape.clone())
                        .position(*finger_from_shape)
                        .mass_properties(*props)
                        .friction(self.friction)
                        .collision_groups(Self::groups()),
                    Some(body),
                );
            }
            let finger_from_frame = urdf::child_joint_frame(model.axis);
            let palm_from_frame = model.palm_from_joint * finger_from_frame;
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_PRISMATIC_AXES)
                .local_frame1(palm_from_frame)
                .local_frame2(finger_from_frame)
                .limits(JointAxis::LinX, model.limits)
                .motor_model(JointAxis::LinX, MotorModel::ForceBased)
                .motor_position(JointAxis::LinX, q, FINGER_STIFFNESS, FINGER_DAMPING)
                .motor_max_force(JointAxis::LinX, self.grip_force)
                .contacts_enabled(false)
                .build();
            joints.push(world.insert_impulse_joint(palm, body, joint));
            fingers[i] = body;
        }
        GripperHandles {
            palm,
            fingers,
            joints: [joints[0], joints[1]],
        }
    }

    /// Puts the gripper at `world_from_palm` with both fingers at `q`, at rest.
    pub fn teleport(
        &self,
        world: &mut PhysicsWorld,
        handles: &GripperHandles,
        world_from_palm: Pose,
        q: f32,
    ) {
        if let Some(palm) = world.bodies.get_mut(handles.palm) {
            palm.set_position(world_from_palm, true);
            palm.set_next_kinematic_position(world_from_palm);
        }
        for finger in 0..2 {
            let pose = self.world_from_finger(&world_from_palm, finger, q);
            if let Some(body) = world.bodies.get_mut(handles.fingers[finger]) {
                body.set_position(pose, true);
                body.set_linvel(Vector::ZERO, true);
                body.set_angvel(Vector::ZERO, true);
            }
        }
        self.set_finger_target(world, handles, q);
    }

    /// Moves the command's finger target one physics step towards open or closed (at the joint's
    /// velocity limit), hands it to the motors and sets the solver for a grasp
    /// ([`Self::set_solver_for_grasp`]): what the gripper needs before each physics step.
    pub fn advance_fingers(
        &self,
        world: &mut PhysicsWorld,
        handles: &GripperHandles,
        command: &mut GripperCommand,
        dt: f32,
    ) {
        command.finger_target = self.next_finger_target(command, dt);
        self.set_finger_target(world, handles, command.finger_target);
        self.set_solver_for_grasp(world, handles, command);
    }

    /// The finger motors' target one physics step of `dt` after `command`'s: towards open, or
    /// past closed (it keeps squeezing), at the joints' velocity limit.
    pub fn next_finger_target(&self, command: &GripperCommand, dt: f32) -> f32 {
        let goal = if command.closed {
            self.closed_value() - SQUEEZE_OVERSHOOT
        } else {
            self.open_value()
        };
        let max_move = self.fingers[0].max_speed.min(self.fingers[1].max_speed) * dt;
        command.finger_target + (goal - command.finger_target).clamp(-max_move, max_move)
    }

    fn set_finger_target(&self, world: &mut PhysicsWorld, handles: &GripperHandles, q: f32) {
        for joint in handles.joints {
            if let Some(joint) = world.impulse_joints.get_mut(joint, true) {
                joint
                    .data
                    .set_motor_position(JointAxis::LinX, q, FINGER_STIFFNESS, FINGER_DAMPING);
            }
        }
    }

    /// Whether the fingers hold something: commanded closed, and both stopped more than
    /// [`HOLD_GAP`] short of closed.
    pub fn holds(
        &self,
        world: &PhysicsWorld,
        handles: &GripperHandles,
        command: &GripperCommand,
    ) -> bool {
        command.closed
            && self
                .finger_values(world, handles)
                .iter()
                .all(|&q| q > self.closed_value() + HOLD_GAP)
    }

    /// Whether the fingers squeeze something with their full force: they hold
    /// ([`Self::holds`]) and the motors' ramped target has passed both fingers by more than
    /// the error that saturates the force cap (`grip_force / FINGER_STIFFNESS`, 3.5 mm at
    /// 70 N). While the fingers are still closing it is false.
    pub fn squeezes(
        &self,
        world: &PhysicsWorld,
        handles: &GripperHandles,
        command: &GripperCommand,
    ) -> bool {
        let saturating = self.grip_force / FINGER_STIFFNESS;
        self.holds(world, handles, command)
            && self
                .finger_values(world, handles)
                .iter()
                .all(|&q| q - command.finger_target >= saturating)
    }

    /// Whether a grasp's close has not finished: the motors' target has not reached its end
    /// (it ramps from open at the fingers' velocity limit, over at most the full stroke: 0.25 s
    /// for the Franka hand; before the first close command it has not started), both fingers
    /// are more than [`HOLD_GAP`] short of closed, and they do not squeeze anything yet
    /// ([`Self::squeezes`]).
    pub fn closing(
        &self,
        world: &PhysicsWorld,
        handles: &GripperHandles,
        command: &GripperCommand,
    ) -> bool {
        let ramping = command.finger_target > self.closed_value() - SQUEEZE_OVERSHOOT + 1e-6;
        let apart = self
            .finger_values(world, handles)
            .iter()
            .all(|&q| q > self.closed_value() + HOLD_GAP);
        ramping && apart && !self.squeezes(world, handles, command)
    }

    /// Sets the solver for the next physics step: friction in rapier's biased (position-
    /// correcting) pass while the fingers hold something, else rapier's default (friction only
    /// in the relax pass, which is cheaper). Without it a squeeze locks a preload in: the
    /// frictionless position corrections let a clamped can slip 1.1 mm into the table and the
    /// relax pass's friction then holds it there, pressed down with 62 N (30 times its weight);
    /// with it, 34 N on a rim edge. docs/runtime.md, "Contact settings changed from rapier's
    /// defaults".
    fn set_solver_for_grasp(
        &self,
        world: &mut PhysicsWorld,
        handles: &GripperHandles,
        command: &GripperCommand,
    ) {
        world.integration_parameters.friction_in_bias_pass = self.holds(world, handles, command);
    }

    /// The current opening of each finger (joint values, metres).
    pub fn finger_values(&self, world: &PhysicsWorld, handles: &GripperHandles) -> [f32; 2] {
        let mut values = [0.0; 2];
        let Some(palm) = world.bodies.get(handles.palm) else {
            return values;
        };
        for (i, model) in self.fingers.iter().enumerate() {
            if let Some(finger) = world.bodies.get(handles.fingers[i]) {
                let finger_from_frame = urdf::child_joint_frame(model.axis);
                values[i] = urdf::joint_value(
                    palm.position(),
                    &(model.palm_from_joint * finger_from_frame),
                    finger.position(),
                    &finger_from_frame,
                    false,
                );
            }
        }
        values
    }
}
