//! The contact action space's sampler (ZeroBot, after HACMan): candidate gripper poses at points
//! sampled uniformly by area on the object's mesh in its current pose, oriented by the surface
//! normal, filtered for collisions with batched parry queries.
//!
//! - **push**: the gripper closed, its approach axis (palm +z) along the inward normal tilted by
//!   a random angle up to [`MAX_PUSH_TILT`] towards the world's down, the fingertips
//!   [`PUSH_STANDOFF`] plus the plan's contact margin short of the point along that axis, a
//!   random roll about it.
//! - **grasp**: the gripper open, its closing axis (palm +y) along the normal, so that the
//!   fingers span the object between the sampled point and the opposite surface found by a ray
//!   cast through the mesh; the tool centre point at their midpoint; the approach axis random in
//!   the plane normal to the closing axis, turned to come from above the table (`z ≤ 0`).
//!
//! A candidate is valid when the gripper at it (open or closed as its type needs) keeps the
//! runtime's teleport margin to the object and the background, and its tool centre point is in
//! the workspace: exactly the test a teleport makes, so a valid candidate always teleports. In the
//! transfer evaluation ([`crate::transfer`]) the surface and the object tested against are the
//! trained mesh at its tracked pose, and the real object may refuse the teleport.

use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::query::{Ray, RayCast};
use rapier3d::parry::shape::TriMesh;

use crate::env::{Env, EnvContext, Obstacles};
use crate::math::SplitMix64;
use crate::shapes::{AreaSampler, Mesh};
use crate::state::State;

/// Gap between the fingertips of a push candidate and the surface, before the plan's contact
/// margin is added, metres: the teleport margin plus a little.
pub const PUSH_STANDOFF: f32 = 0.003;
/// The largest tilt of a push's approach from the inward normal towards the world's down,
/// radians: a parallel-jaw hand pushing the side of a low object has to come from above, or its
/// palm hits the table.
pub const MAX_PUSH_TILT: f32 = 1.05;

pub use zerobot_plan::ContactKind;

/// One candidate contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub kind: ContactKind,
    pub world_from_palm: Pose,
    /// The sampled surface point and its outward normal, world frame.
    pub point: Vector,
    pub normal: Vector,
}

/// What one env's sampling produced.
#[derive(Debug, Clone, Default)]
pub struct Sampled {
    /// The valid candidates, in sampling order.
    pub candidates: Vec<Candidate>,
    /// How many were drawn (valid or not).
    pub drawn: usize,
}

/// The object's surface, prepared once per scene: cumulative triangle areas, face normals, and a
/// triangle mesh for the grasp ray casts (object frame).
#[derive(Debug, Clone)]
pub struct ContactSampler {
    area: AreaSampler,
    normals: Vec<Vector>,
    mesh: Option<TriMesh>,
    surface: Mesh,
    contact_margin: f32,
    /// How far the fingertips reach past the tool centre point along the approach axis.
    tip_beyond_tcp: f32,
    /// The widest object span the open gripper straddles, metres.
    max_span: f32,
    /// How far the closed fingers reach sideways from the approach axis, metres.
    finger_radius: f32,
}

impl ContactSampler {
    pub fn new(context: &EnvContext) -> ContactSampler {
        let scene = &context.scene;
        let surface = context.perceived_surface();
        let normals = surface
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| surface.vertices[i as usize]);
                (b - a).cross(c - a).try_normalize().unwrap_or(Vector::Z)
            })
            .collect();
        let mesh = TriMesh::new(surface.vertices.clone(), surface.triangles.clone()).ok();
        let gripper = &scene.gripper;
        let palm_from_tcp = gripper.palm_from_tcp;
        let closed = gripper.closed_value();
        let tip_beyond_tcp = gripper
            .world_shapes(&Pose::IDENTITY, closed)
            .iter()
            .map(|(pose, shape)| shape.compute_aabb(pose).maxs.z)
            .fold(palm_from_tcp.translation.z, f32::max)
            - palm_from_tcp.translation.z;
        let finger_radius = (0..2)
            .flat_map(|f| {
                let world_from_finger = gripper.world_from_finger(&Pose::IDENTITY, f, closed);
                gripper.fingers[f]
                    .shapes
                    .iter()
                    .map(move |(p, s)| s.compute_aabb(&(world_from_finger * *p)))
            })
            .map(|aabb| {
                let x = aabb.mins.x.abs().max(aabb.maxs.x.abs()) - palm_from_tcp.translation.x;
                let y = aabb.mins.y.abs().max(aabb.maxs.y.abs()) - palm_from_tcp.translation.y;
                (x * x + y * y).sqrt()
            })
            .fold(0.0f32, f32::max);
        let open = gripper.open_value();
        let max_span = 2.0 * (open - closed) - 2.0 * crate::env::TELEPORT_MARGIN;
        ContactSampler {
            area: AreaSampler::new(surface),
            normals,
            mesh,
            surface: surface.clone(),
            contact_margin: scene.config.train.action_space.sampler.contact_margin as f32,
            tip_beyond_tcp,
            max_span,
            finger_radius,
        }
    }

    /// Whether there is a surface to sample on.
    pub fn is_empty(&self) -> bool {
        self.area.is_empty()
    }

    /// A point uniform by area on the surface and its face normal, object frame.
    pub fn surface_point(&self, rng: &mut SplitMix64) -> Option<(Vector, Vector)> {
        let (point, index) = self.area.sample(&self.surface, rng)?;
        Some((point, self.normals[index]))
    }

    /// Draws `count` candidates of the `kinds` (cycled at random) for `env` as it is now and keeps
    /// the valid ones.
    pub fn sample(
        &self,
        env: &Env,
        context: &EnvContext,
        kinds: &[ContactKind],
        count: usize,
        rng: &mut SplitMix64,
    ) -> Sampled {
        let mut sampled = Sampled::default();
        if kinds.is_empty() || self.is_empty() {
            return sampled;
        }
        let world_from_object = env.perceived_part_pose(context);
        // Nothing moves during a decision: the obstacles' bounding boxes are computed once.
        let obstacles = env.perceived_obstacles(context);
        for _ in 0..count {
            sampled.drawn += 1;
            let kind = kinds[(rng.next_u64() % kinds.len() as u64) as usize];
            let Some((local_point, local_normal)) = self.surface_point(rng) else {
                continue;
            };
            let roll = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI) as f32;
            let tilt = rng.uniform(0.0, f64::from(MAX_PUSH_TILT)) as f32;
            let Some(world_from_tcp) = self.candidate_tcp(
                &world_from_object,
                kind,
                local_point,
                local_normal,
                roll,
                tilt,
            ) else {
                continue;
            };
            let world_from_palm = world_from_tcp * context.scene.gripper.palm_from_tcp.inverse();
            if !in_workspace(context, world_from_tcp.translation) {
                continue;
            }
            if gripper_collides(&obstacles, context, &world_from_palm, kind) {
                continue;
            }
            sampled.candidates.push(Candidate {
                kind,
                world_from_palm,
                point: world_from_object.transform_point(local_point),
                normal: world_from_object.rotation * local_normal,
            });
        }
        sampled
    }

    /// The tool centre point (world frame) of a `kind` contact at `local_point` with outward
    /// `local_normal` (object frame), `angle` the roll (push) or approach angle (grasp); `None`
    /// when no grasp spans the object there.
    pub fn candidate_tcp(
        &self,
        world_from_object: &Pose,
        kind: ContactKind,
        local_point: Vector,
        local_normal: Vector,
        angle: f32,
        tilt: f32,
    ) -> Option<Pose> {
        let down = world_from_object.rotation.inverse() * -Vector::Z;
        let tcp_in_object = match kind {
            ContactKind::Push => Some(self.push_pose(local_point, local_normal, angle, tilt, down)),
            ContactKind::Grasp => self.grasp_pose(local_point, local_normal, angle, down),
        }?;
        Some(*world_from_object * tcp_in_object)
    }

    /// The tool centre point of a push at `point` (object frame): approach along −normal, turned
    /// by `tilt` towards the world's down (`down`, object frame) but never past it.
    fn push_pose(&self, point: Vector, normal: Vector, roll: f32, tilt: f32, down: Vector) -> Pose {
        let inward = -normal;
        let towards = down - inward * inward.dot(down);
        let (approach, tilt) = match towards.try_normalize() {
            Some(perp) => {
                let tilt = tilt.min(inward.dot(down).clamp(-1.0, 1.0).acos());
                ((inward * tilt.cos() + perp * tilt.sin()).normalize(), tilt)
            }
            None => (inward, 0.0),
        };
        let rotation = (Rotation::from_axis_angle(approach, roll)
            * Rotation::from_rotation_arc(Vector::Z, approach))
        .normalize();
        // A tilted finger's edge comes closer to the surface than its tip's centre.
        let standoff = self.tip_beyond_tcp
            + PUSH_STANDOFF
            + self.contact_margin
            + self.finger_radius * tilt.sin();
        Pose::from_parts(point - approach * standoff, rotation)
    }

    /// The tool centre point of a grasp at `point` (object frame; `down` is the world's −z in
    /// that frame), or `None` when the object is wider there than the open gripper or the ray
    /// finds no opposite surface.
    fn grasp_pose(&self, point: Vector, normal: Vector, angle: f32, down: Vector) -> Option<Pose> {
        let mesh = self.mesh.as_ref()?;
        let inward = -normal;
        let start = point + inward * 1e-4;
        let ray = Ray::new(start, inward);
        let span = mesh.cast_local_ray(&ray, self.max_span, false)? + 1e-4;
        if span > self.max_span {
            return None;
        }
        let mid = point + inward * (span * 0.5);
        // The approach axis: any unit vector normal to the closing axis, from above the table.
        let helper = if normal.x.abs() < 0.9 {
            Vector::X
        } else {
            Vector::Y
        };
        let u = normal.cross(helper).normalize();
        let v = normal.cross(u);
        let mut approach = u * angle.cos() + v * angle.sin();
        if approach.dot(down) < 0.0 {
            approach = -approach;
        }
        Some(Pose::from_parts(mid, frame_from_axes(approach, normal)))
    }

    /// The state vector `env` would have with its gripper at `candidate`: what V(s′) scores.
    pub fn imagined_state(
        &self,
        base: &crate::state::StateValues,
        context: &EnvContext,
        candidate: &Candidate,
    ) -> State {
        let gripper = &context.scene.gripper;
        let open = candidate.kind.open();
        let q = if open {
            gripper.open_value()
        } else {
            gripper.closed_value()
        };
        let mut values = *base;
        values.left_finger = gripper
            .world_from_finger(&candidate.world_from_palm, 0, q)
            .translation;
        values.right_finger = gripper
            .world_from_finger(&candidate.world_from_palm, 1, q)
            .translation;
        values.gripper_rotation = candidate.world_from_palm.rotation;
        values.closed = !open;
        context.layout.write(&values)
    }
}

/// Levels of the CRL-Octree baseline's zoom: the chosen cell after the last level has the
/// workspace's size / 2⁵ (a 1 m workspace gives 3 cm cells).
pub const OCTREE_LEVELS: usize = 5;

/// An axis-aligned cell of the CRL-Octree zoom, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub min: Vector,
    pub max: Vector,
}

impl Cell {
    /// The scene's workspace: the octree's root.
    pub fn workspace(context: &EnvContext) -> Cell {
        let w = &context.scene.config.sim.workspace;
        let v = |a: [f64; 3]| Vector::new(a[0] as f32, a[1] as f32, a[2] as f32);
        Cell {
            min: v(w.min),
            max: v(w.max),
        }
    }

    pub fn centre(&self) -> Vector {
        (self.min + self.max) * 0.5
    }

    /// The eight octants, in x-fastest order.
    pub fn children(&self) -> [Cell; 8] {
        let c = self.centre();
        std::array::from_fn(|k| {
            let pick = |bit: usize, lo: f32, mid: f32, hi: f32| {
                if k & bit == 0 { (lo, mid) } else { (mid, hi) }
            };
            let (x0, x1) = pick(1, self.min.x, c.x, self.max.x);
            let (y0, y1) = pick(2, self.min.y, c.y, self.max.y);
            let (z0, z1) = pick(4, self.min.z, c.z, self.max.z);
            Cell {
                min: Vector::new(x0, y0, z0),
                max: Vector::new(x1, y1, z1),
            }
        })
    }
}

/// The CRL-Octree baseline's candidate for a cell: the tool centre point at the cell's centre,
/// approaching straight down (the scene gives no surface to orient by), `angle` the roll (push)
/// or the closing axis's heading (grasp); `None` when the gripper there would collide or leave
/// the workspace.
pub fn octree_candidate(
    obstacles: &Obstacles,
    context: &EnvContext,
    cell: &Cell,
    kind: ContactKind,
    angle: f32,
) -> Option<Candidate> {
    let gripper = &context.scene.gripper;
    let down = -Vector::Z;
    let rotation = match kind {
        ContactKind::Push => (Rotation::from_axis_angle(down, angle)
            * Rotation::from_rotation_arc(Vector::Z, down))
        .normalize(),
        ContactKind::Grasp => frame_from_axes(down, Vector::new(angle.cos(), angle.sin(), 0.0)),
    };
    let world_from_tcp = Pose::from_parts(cell.centre(), rotation);
    if !in_workspace(context, world_from_tcp.translation) {
        return None;
    }
    let world_from_palm = world_from_tcp * gripper.palm_from_tcp.inverse();
    if gripper_collides(obstacles, context, &world_from_palm, kind) {
        return None;
    }
    Some(Candidate {
        kind,
        world_from_palm,
        point: cell.centre(),
        normal: -down,
    })
}

/// The rotation whose +z is `approach` and whose +y is `closing` (taken normal to `approach`).
pub fn frame_from_axes(approach: Vector, closing: Vector) -> Rotation {
    let align = Rotation::from_rotation_arc(Vector::Z, approach);
    let y = align * Vector::Y;
    let closing = (closing - approach * closing.dot(approach))
        .try_normalize()
        .unwrap_or(y);
    let angle = y.cross(closing).dot(approach).atan2(y.dot(closing));
    (Rotation::from_axis_angle(approach, angle) * align).normalize()
}

/// Whether the gripper at `world_from_palm`, open or closed as `kind` arrives, comes within the
/// teleport margin of an object or background collider: the test a teleport makes.
fn gripper_collides(
    obstacles: &Obstacles,
    context: &EnvContext,
    world_from_palm: &Pose,
    kind: ContactKind,
) -> bool {
    let gripper = &context.scene.gripper;
    let q = if kind.open() {
        gripper.open_value()
    } else {
        gripper.closed_value()
    };
    obstacles.blocked(context, world_from_palm, q)
}

fn in_workspace(context: &EnvContext, p: Vector) -> bool {
    let w = &context.scene.config.sim.workspace;
    let p = p.to_array();
    (0..3).all(|i| f64::from(p[i]) >= w.min[i] && f64::from(p[i]) <= w.max[i])
}

/// The contact types of a stage, in order, each once.
pub fn stage_kinds(contacts: &[ContactKind]) -> Vec<ContactKind> {
    let mut kinds = Vec::new();
    for &kind in contacts {
        if !kinds.contains(&kind) {
            kinds.push(kind);
        }
    }
    kinds
}

#[cfg(test)]
mod tests {
    #[test]
    fn octants_are_ordered_x_fastest() {
        let root = super::Cell {
            min: super::Vector::ZERO,
            max: super::Vector::new(2.0, 4.0, 8.0),
        };
        let c = root.children();
        assert_eq!(c[0].max, super::Vector::new(1.0, 2.0, 4.0));
        assert_eq!(c[1].min, super::Vector::new(1.0, 0.0, 0.0));
        assert_eq!(c[2].min, super::Vector::new(0.0, 2.0, 0.0));
        assert_eq!(c[7].min, super::Vector::new(1.0, 2.0, 4.0));
        assert_eq!(c[7].max, root.max);
    }

    use super::*;

    #[test]
    fn frame_from_axes_maps_z_and_y() {
        let approach = Vector::new(0.3, -0.2, -0.9).normalize();
        let closing = approach.cross(Vector::X).normalize();
        let r = frame_from_axes(approach, closing);
        assert!((r * Vector::Z - approach).length() < 1e-5);
        assert!((r * Vector::Y - closing).length() < 1e-5);
    }
}
