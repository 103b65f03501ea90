//! The articulated object (e.g. a microwave and its door) from its URDF: every link a body with
//! its collision geometry, the plan's tracked joint with the plan's limits and the URDF damping,
//! the root fixed to the world at `world_from_base` when `fixed_base`.
//!
//! Fixed links keep their meshes as exact triangle meshes (a microwave's cavity stays open);
//! moving links get one convex hull per connected component of their mesh (a door's slab and its
//! handle stay apart, so a finger fits behind the handle).

use std::collections::HashMap;
use std::path::Path;

use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::*;
use zerobot_plan::{ArticulationConfig, JointType, LinkAsset};

use crate::error::BuildError;
use crate::math::pose_from_plan;
use crate::urdf::{self, MeshUse};

#[derive(Debug, Clone)]
pub struct LinkModel {
    pub name: String,
    /// The link's pose at the rest configuration (every joint at 0, clamped into its limits).
    pub world_from_link_at_rest: Pose,
    pub shapes: Vec<(Pose, SharedShape)>,
    /// The shapes as the link's one collider (`world::one_collider`); `None` without shapes.
    pub collider: Option<SharedShape>,
    pub mass_properties: Option<MassProperties>,
    pub fixed: bool,
}

#[derive(Debug, Clone)]
pub struct JointModel {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    pub parent_from_frame: Pose,
    pub child_from_frame: Pose,
    pub kind: JointKind,
    pub limits: Option<[f32; 2]>,
    pub damping: f32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    Prismatic,
}

#[derive(Debug, Clone)]
pub struct ArticulationModel {
    pub links: Vec<LinkModel>,
    pub joints: Vec<JointModel>,
    /// Index into `joints` of the plan's joint.
    pub tracked_joint: usize,
    /// Index into `links` of the plan's tracked link.
    pub tracked_link: usize,
    /// Index into `links` of the URDF's root link.
    pub root: usize,
    pub friction: f32,
}

/// A link's collision shapes from its part of the fitted mesh (link frame): the part's convex
/// decomposition, for the fixed root too. A cut part is an open shell: as exact triangles the
/// body would be hollow behind its door, and contacts teleported inside it would push the door
/// open from within; the hulls make it solid, as the real object is. Without a decomposition,
/// the exact triangles (fixed) or one hull per connected component (moving).
fn part_shapes(
    part: &LinkAsset,
    plan_dir: &Path,
    mesh_use: MeshUse,
) -> Result<Vec<(Pose, SharedShape)>, BuildError> {
    let shapes = if part.hulls.is_empty() {
        let path = plan_dir.join(&part.mesh);
        let mesh = crate::shapes::Mesh::load(&path, 1.0)?;
        let shapes = match mesh_use {
            MeshUse::TriMesh => vec![mesh.trimesh(&path)?],
            MeshUse::ConvexComponents => mesh.component_hulls(),
        };
        if shapes.is_empty() {
            return Err(BuildError::DegenerateHull { path });
        }
        shapes
    } else {
        crate::world::hull_shapes(&plan_dir.join(&part.hulls))?
    };
    Ok(shapes.into_iter().map(|s| (Pose::IDENTITY, s)).collect())
}

/// One articulation in one world.
#[derive(Debug, Clone, PartialEq)]
pub struct ArticulationHandles {
    pub links: Vec<RigidBodyHandle>,
    pub joints: Vec<ImpulseJointHandle>,
}

impl ArticulationModel {
    /// The articulation of `config`; with `parts` (the fitted mesh cut into links, relative to
    /// `plan_dir`), each link collides with its part instead of the URDF's meshes.
    pub fn load(
        config: &ArticulationConfig,
        base_dir: &Path,
        friction: f32,
        parts: Option<(&[LinkAsset], &Path)>,
    ) -> Result<ArticulationModel, BuildError> {
        let source = urdf::read_urdf(&config.urdf, base_dir)?;
        let robot = &source.robot;
        let structure = |problem: String| BuildError::ArticulationStructure {
            path: source.name.clone(),
            problem,
        };
        let index: HashMap<&str, usize> = robot
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        let root = robot
            .links
            .iter()
            .position(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
            .ok_or_else(|| structure("has no root link".into()))?;

        // Rest poses by walking the tree from the root.
        let mut world_from_link: Vec<Option<Pose>> = vec![None; robot.links.len()];
        world_from_link[root] = Some(pose_from_plan(&config.world_from_base));
        let mut joints = Vec::new();
        let mut tracked_joint = None;
        for _ in 0..robot.links.len() {
            for joint in &robot.joints {
                let (Some(&parent), Some(&child)) = (
                    index.get(joint.parent.link.as_str()),
                    index.get(joint.child.link.as_str()),
                ) else {
                    return Err(structure(format!(
                        "has a joint `{}` between unknown links",
                        joint.name
                    )));
                };
                let Some(world_from_parent) = world_from_link[parent] else {
                    continue;
                };
                if world_from_link[child].is_some() {
                    continue;
                }
                let is_tracked = joint.name == config.joint;
                let kind = match joint.joint_type {
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                        JointKind::Revolute
                    }
                    urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                    urdf_rs::JointType::Fixed => JointKind::Fixed,
                    _ => {
                        return Err(structure(format!(
                            "has a joint `{}` of a type the runtime does not simulate (floating, planar or spherical)",
                            joint.name
                        )));
                    }
                };
                let limits = if is_tracked {
                    Some([config.limits[0] as f32, config.limits[1] as f32])
                } else if matches!(joint.joint_type, urdf_rs::JointType::Continuous) {
                    None
                } else {
                    let (l, u) = (joint.limit.lower as f32, joint.limit.upper as f32);
                    (l.is_finite() && u.is_finite() && u >= l).then_some([l, u])
                };
                if is_tracked {
                    let expected = match config.joint_type {
                        JointType::Revolute => JointKind::Revolute,
                        JointType::Prismatic => JointKind::Prismatic,
                    };
                    if kind != expected {
                        return Err(structure(format!(
                            "has the joint `{}` of another type than the plan says",
                            joint.name
                        )));
                    }
                    tracked_joint = Some(joints.len());
                }
                let rest = limits.map_or(0.0, |[l, u]| 0.0f32.clamp(l, u));
                let child_from_frame = urdf::child_joint_frame(urdf::vector_from(&joint.axis.xyz));
                let parent_from_frame = urdf::pose_from_origin(&joint.origin) * child_from_frame;
                let frame_motion = match kind {
                    JointKind::Fixed => Pose::IDENTITY,
                    JointKind::Revolute => {
                        Pose::from_rotation(rapier3d::math::Rotation::from_rotation_x(rest))
                    }
                    JointKind::Prismatic => Pose::from_translation(Vector::X * rest),
                };
                world_from_link[child] = Some(
                    world_from_parent
                        * parent_from_frame
                        * frame_motion
                        * child_from_frame.inverse(),
                );
                joints.push(JointModel {
                    name: joint.name.clone(),
                    parent,
                    child,
                    parent_from_frame,
                    child_from_frame,
                    kind,
                    limits,
                    damping: joint.dynamics.as_ref().map_or(0.0, |d| d.damping as f32),
                });
            }
        }
        let tracked_joint =
            tracked_joint.ok_or_else(|| structure(format!("has no joint `{}`", config.joint)))?;
        let tracked_link = *index
            .get(config.tracked_link.as_str())
            .ok_or_else(|| structure(format!("has no link `{}`", config.tracked_link)))?;

        let mut links = Vec::with_capacity(robot.links.len());
        for (i, link) in robot.links.iter().enumerate() {
            let fixed = i == root && config.fixed_base;
            let mesh_use = if fixed {
                MeshUse::TriMesh
            } else {
                MeshUse::ConvexComponents
            };
            let inertial = &link.inertial;
            let mass = inertial.mass.value as f32;
            let mass_properties = (mass > 0.0).then(|| {
                let com = urdf::pose_from_origin(&inertial.origin);
                MassProperties::with_principal_inertia_frame(
                    com.translation,
                    mass,
                    Vector::new(
                        inertial.inertia.ixx as f32,
                        inertial.inertia.iyy as f32,
                        inertial.inertia.izz as f32,
                    ),
                    com.rotation,
                )
            });
            let shapes = match parts {
                None => urdf::link_shapes(link, &source.dir, mesh_use)?,
                Some((parts, plan_dir)) => match parts.iter().find(|p| p.link == link.name) {
                    Some(part) => part_shapes(part, plan_dir, mesh_use)?,
                    // A link no region names has no geometry of the fitted mesh.
                    None => Vec::new(),
                },
            };
            links.push(LinkModel {
                name: link.name.clone(),
                world_from_link_at_rest: world_from_link[i]
                    .ok_or_else(|| structure(format!("has the link `{}` detached", link.name)))?,
                collider: (!shapes.is_empty())
                    .then(|| crate::world::one_collider(shapes.iter().cloned())),
                shapes,
                mass_properties,
                fixed,
            });
        }
        Ok(ArticulationModel {
            links,
            joints,
            tracked_joint,
            tracked_link,
            root,
            friction,
        })
    }

    pub fn insert(&self, world: &mut PhysicsWorld) -> ArticulationHandles {
        let mut links = Vec::with_capacity(self.links.len());
        for link in &self.links {
            let mut builder = if link.fixed {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            }
            .pose(link.world_from_link_at_rest);
            if let (false, Some(mprops)) = (link.fixed, link.mass_properties) {
                builder = builder.additional_mass_properties(mprops);
            }
            let body = world.insert_body(builder);
            if let Some(shape) = &link.collider {
                world.insert_collider(
                    ColliderBuilder::new(shape.clone())
                        .density(if link.mass_properties.is_some() {
                            0.0
                        } else {
                            1000.0
                        })
                        .friction(self.friction),
                    Some(body),
                );
            }
            links.push(body);
        }
        let mut joints = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let (mask, axis) = match joint.kind {
                JointKind::Fixed => (JointAxesMask::LOCKED_FIXED_AXES, JointAxis::AngX),
                JointKind::Revolute => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
            };
            let mut builder = GenericJointBuilder::new(mask)
                .local_frame1(joint.parent_from_frame)
                .local_frame2(joint.child_from_frame)
                .contacts_enabled(false);
            if joint.kind != JointKind::Fixed {
                if let Some(limits) = joint.limits {
                    builder = builder.limits(axis, limits);
                }
                if joint.damping > 0.0 {
                    // A velocity motor towards 0 with this factor is viscous damping.
                    builder = builder
                        .motor_model(axis, MotorModel::ForceBased)
                        .motor_velocity(axis, 0.0, joint.damping);
                }
            }
            joints.push(world.insert_impulse_joint(
                links[joint.parent],
                links[joint.child],
                builder.build(),
            ));
        }
        ArticulationHandles { links, joints }
    }

    /// Puts every link back at its rest pose, at rest.
    pub fn reset(&self, world: &mut PhysicsWorld, handles: &ArticulationHandles) {
        for (link, &handle) in self.links.iter().zip(&handles.links) {
            if link.fixed {
                continue;
            }
            // A floating root goes back too: every link starts at rest.
            if let Some(body) = world.bodies.get_mut(handle) {
                body.set_position(link.world_from_link_at_rest, true);
                body.set_linvel(Vector::ZERO, true);
                body.set_angvel(Vector::ZERO, true);
            }
        }
    }

    /// The tracked joint's value: radians (revolute) or metres (prismatic).
    pub fn joint_value(&self, world: &PhysicsWorld, handles: &ArticulationHandles) -> f32 {
        let joint = &self.joints[self.tracked_joint];
        let (Some(parent), Some(child)) = (
            world.bodies.get(handles.links[joint.parent]),
            world.bodies.get(handles.links[joint.child]),
        ) else {
            return f32::NAN;
        };
        urdf::joint_value(
            parent.position(),
            &joint.parent_from_frame,
            child.position(),
            &joint.child_from_frame,
            joint.kind == JointKind::Revolute,
        )
    }

    /// Whether `link` is the tracked joint's child or one of its descendants: a link the tracked
    /// joint moves.
    pub fn moved_by_tracked_joint(&self, link: usize) -> bool {
        let child = self.joints[self.tracked_joint].child;
        let mut current = link;
        // A tree has at most `links` edges on a path to the root.
        for _ in 0..=self.links.len() {
            if current == child {
                return true;
            }
            match self.joints.iter().find(|j| j.child == current) {
                Some(joint) => current = joint.parent,
                None => return false,
            }
        }
        false
    }

    /// Where `link` (moved by the tracked joint, see [`Self::moved_by_tracked_joint`]) is when
    /// the tracked joint is at `value` and every other joint where it is now: the joint's motion
    /// from its current value to `value` applied to the link's current pose.
    pub fn link_pose_at_joint(
        &self,
        world: &PhysicsWorld,
        handles: &ArticulationHandles,
        link: usize,
        value: f32,
    ) -> Pose {
        let joint = &self.joints[self.tracked_joint];
        let pose = |i: usize| {
            world
                .bodies
                .get(handles.links[i])
                .map_or(Pose::IDENTITY, |b| *b.position())
        };
        let motion = |q: f32| match joint.kind {
            JointKind::Fixed => Pose::IDENTITY,
            JointKind::Revolute => {
                Pose::from_rotation(rapier3d::math::Rotation::from_rotation_x(q))
            }
            JointKind::Prismatic => Pose::from_translation(Vector::X * q),
        };
        let world_from_frame = pose(joint.parent) * joint.parent_from_frame;
        let now = self.joint_value(world, handles);
        let child_at = |q: f32| world_from_frame * motion(q) * joint.child_from_frame.inverse();
        let world_from_child_now = if now.is_finite() {
            child_at(now)
        } else {
            pose(joint.child)
        };
        child_at(value) * world_from_child_now.inverse() * pose(link)
    }

    pub fn tracked_link_pose(&self, world: &PhysicsWorld, handles: &ArticulationHandles) -> Pose {
        world
            .bodies
            .get(handles.links[self.tracked_link])
            .map_or(Pose::IDENTITY, |b| *b.position())
    }

    /// The root link (what the state reports as the object when the scene is articulated).
    pub fn root_pose(&self, world: &PhysicsWorld, handles: &ArticulationHandles) -> Pose {
        world
            .bodies
            .get(handles.links[self.root])
            .map_or(Pose::IDENTITY, |b| *b.position())
    }
}
