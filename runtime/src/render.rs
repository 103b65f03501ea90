//! Pictures of a scene from the task's camera, by ray casting with parry: the object at its
//! real2sim initial pose (the plan's metric mesh), the background bodies, the gripper at its home
//! pose with open fingers, and the goal as a translucent ghost of the object (of the tracked
//! joint's moving links at the goal joint value, when the scene is articulated). Shading is
//! Lambert by the surface normal, with one light at the camera and one overhead.
//!
//! This is what `zerobot render` draws: a check, by eye, that the plan puts everything where the
//! view shows it. It is not a sensor model (see the asset generator for that).

use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query::{Ray, RayCast};
use rapier3d::prelude::SharedShape;
use rayon::prelude::*;
use zerobot_plan::ViewConfig;

use crate::articulation::{ArticulationModel, JointKind};
use crate::env::{Env, HOME_HEIGHT};
use crate::error::BuildError;
use crate::math::pose_from_plan;
use crate::world::Scene;

/// Views narrower than this are rendered at twice their resolution.
pub const SMALL_VIEW_WIDTH: u32 = 640;
/// Opacity of the goal ghost.
pub const GHOST_ALPHA: f32 = 0.45;
/// Share of the shading that does not depend on the normal.
const AMBIENT: f32 = 0.22;
/// Nothing farther than this from the camera is drawn, metres.
const MAX_DEPTH: f32 = 50.0;

const SKY: [f32; 3] = [0.93, 0.95, 0.98];
const OBJECT: [f32; 3] = [0.90, 0.50, 0.20];
const BACKGROUND: [f32; 3] = [0.72, 0.70, 0.66];
const GRIPPER: [f32; 3] = [0.32, 0.38, 0.50];
const ARTICULATION: [f32; 3] = [0.82, 0.80, 0.74];
const GHOST: [f32; 3] = [0.15, 0.85, 0.35];
const MARKER: [f32; 3] = [0.90, 0.12, 0.12];
/// The contact marker: a ball at the sampled surface point and a stalk along its normal, metres.
const MARKER_RADIUS: f32 = 0.008;
const MARKER_STALK: f32 = 0.05;

/// A pinhole camera in the OpenCV optical frame (x right, y down, z forward), as the plan's view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub width: u32,
    pub height: u32,
    pub world_from_camera: Pose,
}

impl Camera {
    /// The view's camera with its image scaled by `scale` (pixel centres kept aligned).
    pub fn from_view(view: &ViewConfig, scale: u32) -> Camera {
        let k = &view.intrinsics;
        let s = scale.max(1) as f32;
        Camera {
            fx: k.fx as f32 * s,
            fy: k.fy as f32 * s,
            cx: (k.cx as f32 + 0.5) * s - 0.5,
            cy: (k.cy as f32 + 0.5) * s - 0.5,
            width: k.width * scale.max(1),
            height: k.height * scale.max(1),
            world_from_camera: pose_from_plan(&view.world_from_camera),
        }
    }

    /// The view's camera with its image `width` pixels wide (the height in proportion): the
    /// intrinsics scaled by `width / view width`, pixel centres kept aligned.
    pub fn with_width(view: &ViewConfig, width: u32) -> Camera {
        let k = &view.intrinsics;
        let s = width.max(1) as f32 / k.width.max(1) as f32;
        Camera {
            fx: k.fx as f32 * s,
            fy: k.fy as f32 * s,
            cx: (k.cx as f32 + 0.5) * s - 0.5,
            cy: (k.cy as f32 + 0.5) * s - 0.5,
            width: width.max(1),
            height: ((k.height as f32 * s).round() as u32).max(1),
            world_from_camera: pose_from_plan(&view.world_from_camera),
        }
    }

    /// A camera at `eye` looking at `target` (world z up in the picture), `width × height`
    /// pixels with a horizontal field of view of `fov_x` radians.
    pub fn look_at(eye: Vector, target: Vector, width: u32, height: u32, fov_x: f32) -> Camera {
        let forward = (target - eye).try_normalize().unwrap_or(-Vector::Z);
        let right = forward
            .cross(Vector::Z)
            .try_normalize()
            .unwrap_or(Vector::X);
        let down = forward.cross(right);
        let rotation =
            Rotation::from_mat3(&rapier3d::math::Matrix::from_cols(right, down, forward));
        let f = width.max(1) as f32 / 2.0 / (fov_x / 2.0).tan().max(1e-3);
        Camera {
            fx: f,
            fy: f,
            cx: width as f32 / 2.0 - 0.5,
            cy: height as f32 / 2.0 - 0.5,
            width: width.max(1),
            height: height.max(1),
            world_from_camera: Pose::from_parts(eye, rotation.normalize()),
        }
    }

    /// The view's camera, at twice its resolution when it is narrower than [`SMALL_VIEW_WIDTH`].
    pub fn for_picture(view: &ViewConfig) -> Camera {
        let scale = if view.intrinsics.width < SMALL_VIEW_WIDTH {
            2
        } else {
            1
        };
        Camera::from_view(view, scale)
    }

    /// The world ray through the centre of pixel (`u`, `v`).
    pub fn ray(&self, u: u32, v: u32) -> Ray {
        let direction_in_camera = Vector::new(
            (u as f32 - self.cx) / self.fx,
            (v as f32 - self.cy) / self.fy,
            1.0,
        );
        Ray::new(
            self.world_from_camera.translation,
            (self.world_from_camera.rotation * direction_in_camera).normalize(),
        )
    }
}

/// An 8-bit RGB picture, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbPicture {
    pub width: u32,
    pub height: u32,
    /// `width × height × 3` bytes.
    pub pixels: Vec<u8>,
}

/// One shape to draw, placed in the world.
#[derive(Clone)]
struct Item {
    world_from_shape: Pose,
    shape: SharedShape,
    colour: [f32; 3],
    aabb: Aabb,
}

impl Item {
    fn new(world_from_shape: Pose, shape: SharedShape, colour: [f32; 3]) -> Item {
        let aabb = shape.compute_aabb(&world_from_shape);
        Item {
            world_from_shape,
            shape,
            colour,
            aabb,
        }
    }
}

/// What a picture of a scene is made of: opaque items and the goal ghost's items.
#[derive(Clone, Default)]
pub struct Drawing {
    opaque: Vec<Item>,
    ghost: Vec<Item>,
}

/// The gripper's home pose: the plan's `home`, else [`HOME_HEIGHT`] above the object pointing
/// down (as the env's reset puts it).
pub fn world_from_home_palm(scene: &Scene) -> Pose {
    scene.config.sim.gripper.home.as_ref().map_or_else(
        || {
            Pose::from_parts(
                scene.world_from_object.translation + Vector::Z * HOME_HEIGHT,
                Rotation::from_rotation_x(std::f32::consts::PI),
            )
        },
        pose_from_plan,
    )
}

/// The goal pose of the object that starts at `world_from_object` (the plan's goal is relative:
/// a translation in the world frame and a rotation applied on the left, as the env applies it).
pub fn world_from_goal(scene: &Scene, world_from_object: Pose) -> Pose {
    let relative = pose_from_plan(&scene.config.train.goal);
    Pose::from_parts(
        world_from_object.translation + relative.translation,
        (relative.rotation * world_from_object.rotation).normalize(),
    )
}

impl Drawing {
    /// The scene at rest: object at its nominal initial pose, gripper at home (open), goal ghost.
    pub fn of_scene(scene: &Scene) -> Result<Drawing, BuildError> {
        let mut drawing = Drawing::default();
        for body in &scene.background {
            drawing.opaque.push(Item::new(
                body.world_from_shape,
                body.shape.clone(),
                BACKGROUND,
            ));
        }
        let gripper = &scene.gripper;
        for (pose, shape) in
            gripper.world_shapes(&world_from_home_palm(scene), gripper.open_value())
        {
            drawing.opaque.push(Item::new(pose, shape, GRIPPER));
        }
        match &scene.articulation {
            Some(model) => drawing.add_articulation(scene, model),
            None => {
                let mesh = scene.object_surface.trimesh(&scene.config.plan_dir)?;
                let goal = world_from_goal(scene, scene.world_from_object);
                drawing
                    .opaque
                    .push(Item::new(scene.world_from_object, mesh.clone(), OBJECT));
                drawing.ghost.push(Item::new(goal, mesh, GHOST));
            }
        }
        Ok(drawing)
    }

    /// Every link at rest; the tracked joint's child and its descendants again as the ghost, at
    /// the goal joint value (the success criterion's `joint_at_least`, else the upper limit).
    fn add_articulation(&mut self, scene: &Scene, model: &ArticulationModel) {
        for link in &model.links {
            for (link_from_shape, shape) in &link.shapes {
                self.opaque.push(Item::new(
                    link.world_from_link_at_rest * *link_from_shape,
                    shape.clone(),
                    ARTICULATION,
                ));
            }
        }
        let Some(joint) = model.joints.get(model.tracked_joint) else {
            return;
        };
        let limits = scene
            .config
            .sim
            .articulation
            .as_ref()
            .map_or([0.0, 0.0], |a| a.limits);
        let q = scene
            .config
            .train
            .success
            .joint_at_least
            .unwrap_or(limits[1]) as f32;
        let motion = match joint.kind {
            JointKind::Revolute => Pose::from_rotation(Rotation::from_rotation_x(q)),
            JointKind::Prismatic => Pose::from_translation(Vector::X * q),
            JointKind::Fixed => Pose::IDENTITY,
        };
        let (Some(parent), Some(child)) =
            (model.links.get(joint.parent), model.links.get(joint.child))
        else {
            return;
        };
        let world_from_child_at_goal = parent.world_from_link_at_rest
            * joint.parent_from_frame
            * motion
            * joint.child_from_frame.inverse();
        // The same rigid motion carries the child's whole subtree.
        let moved = world_from_child_at_goal * child.world_from_link_at_rest.inverse();
        let mut subtree = vec![joint.child];
        let mut next = 0;
        while let Some(&link) = subtree.get(next) {
            next += 1;
            for j in &model.joints {
                if j.parent == link && !subtree.contains(&j.child) {
                    subtree.push(j.child);
                }
            }
        }
        for link in subtree.iter().filter_map(|&i| model.links.get(i)) {
            for (link_from_shape, shape) in &link.shapes {
                self.ghost.push(Item::new(
                    moved * link.world_from_link_at_rest * *link_from_shape,
                    shape.clone(),
                    GHOST,
                ));
            }
        }
    }

    /// The picture of the drawing from `camera`: rows in parallel on rayon's pool.
    pub fn render(&self, camera: &Camera) -> RgbPicture {
        let width = camera.width as usize;
        let mut pixels = vec![0u8; width * camera.height as usize * 3];
        pixels
            .par_chunks_mut(width * 3)
            .enumerate()
            .for_each(|(v, row)| {
                for (u, pixel) in row.chunks_exact_mut(3).enumerate() {
                    let colour = self.shade(&camera.ray(u as u32, v as u32));
                    for (channel, value) in pixel.iter_mut().zip(colour) {
                        *channel = (value * 255.0).round().clamp(0.0, 255.0) as u8;
                    }
                }
            });
        RgbPicture {
            width: camera.width,
            height: camera.height,
            pixels,
        }
    }

    fn shade(&self, ray: &Ray) -> [f32; 3] {
        let opaque = nearest_hit(&self.opaque, ray, MAX_DEPTH);
        let (depth, mut colour) = match opaque {
            Some((t, normal, item)) => (t, lit(item.colour, normal, ray)),
            None => (MAX_DEPTH, SKY),
        };
        if let Some((_, normal, item)) = nearest_hit(&self.ghost, ray, depth) {
            let ghost = lit(item.colour, normal, ray);
            for (c, g) in colour.iter_mut().zip(ghost) {
                *c = (1.0 - GHOST_ALPHA) * *c + GHOST_ALPHA * g;
            }
        }
        colour
    }
}

/// The nearest item `ray` hits before `max_depth`, with the time of impact and the world normal.
fn nearest_hit<'a>(
    items: &'a [Item],
    ray: &Ray,
    max_depth: f32,
) -> Option<(f32, Vector, &'a Item)> {
    let mut best: Option<(f32, Vector, &Item)> = None;
    for item in items {
        let limit = best.map_or(max_depth, |b| b.0);
        if !item.aabb.intersects_local_ray(ray, limit) {
            continue;
        }
        if let Some(hit) =
            item.shape
                .cast_ray_and_get_normal(&item.world_from_shape, ray, limit, true)
            && hit.time_of_impact < limit
        {
            best = Some((hit.time_of_impact, hit.normal, item));
        }
    }
    best
}

/// Lambert shading: a light at the camera (|cos|, so back faces of open meshes still show) and
/// one straight above.
fn lit(colour: [f32; 3], normal: Vector, ray: &Ray) -> [f32; 3] {
    let normal = normal.try_normalize().unwrap_or(Vector::Z);
    let headlight = normal.dot(ray.dir).abs();
    let overhead = normal.dot(Vector::Z).max(0.0);
    let shade = AMBIENT + (1.0 - AMBIENT) * (0.7 * headlight + 0.3 * overhead);
    colour.map(|c| (c * shade).min(1.0))
}

/// A contact to mark in a frame: the sampled surface point and its outward normal, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMark {
    pub point: Vector,
    pub normal: Vector,
}

/// Draws envs of one scene as their physics has them: what the rollout videos are made of.
pub struct EnvDrawer {
    background: Vec<Item>,
    /// The free object's surface (object frame).
    surface: Option<SharedShape>,
    /// The articulated goal's ghost (the same in every frame).
    articulated_ghost: Vec<Item>,
}

impl EnvDrawer {
    pub fn new(scene: &Scene) -> Result<EnvDrawer, BuildError> {
        let background = scene
            .background
            .iter()
            .map(|b| Item::new(b.world_from_shape, b.shape.clone(), BACKGROUND))
            .collect();
        let (surface, articulated_ghost) = match &scene.articulation {
            Some(model) => {
                let mut drawing = Drawing::default();
                drawing.add_articulation(scene, model);
                (None, drawing.ghost)
            }
            None => (
                Some(scene.object_surface.trimesh(&scene.config.plan_dir)?),
                Vec::new(),
            ),
        };
        Ok(EnvDrawer {
            background,
            surface,
            articulated_ghost,
        })
    }

    /// `env` now: background, gripper and object (or links) where its bodies are, the goal as
    /// the ghost, and `mark` as a red ball with a stalk along the normal.
    pub fn draw(&self, env: &Env, scene: &Scene, mark: Option<&ContactMark>) -> Drawing {
        let mut drawing = Drawing {
            opaque: self.background.clone(),
            ghost: self.articulated_ghost.clone(),
        };
        let bodies = &env.world.physics.bodies;
        let pose_of = |h| bodies.get(h).map(|b| *b.position());
        let gripper = &scene.gripper;
        let handles = &env.world.gripper;
        if let Some(world_from_palm) = pose_of(handles.palm) {
            for (palm_from_shape, shape) in &gripper.palm_shapes {
                drawing.opaque.push(Item::new(
                    world_from_palm * *palm_from_shape,
                    shape.clone(),
                    GRIPPER,
                ));
            }
        }
        for (finger, &handle) in gripper.fingers.iter().zip(&handles.fingers) {
            if let Some(world_from_finger) = pose_of(handle) {
                for (finger_from_shape, shape) in &finger.shapes {
                    drawing.opaque.push(Item::new(
                        world_from_finger * *finger_from_shape,
                        shape.clone(),
                        GRIPPER,
                    ));
                }
            }
        }
        if let (Some(model), Some(links)) = (&scene.articulation, &env.world.articulation) {
            for (link, &handle) in model.links.iter().zip(&links.links) {
                if let Some(world_from_link) = pose_of(handle) {
                    for (link_from_shape, shape) in &link.shapes {
                        drawing.opaque.push(Item::new(
                            world_from_link * *link_from_shape,
                            shape.clone(),
                            ARTICULATION,
                        ));
                    }
                }
            }
        }
        if let Some(surface) = &self.surface {
            let world_from_object = env.world.object_pose(scene);
            drawing
                .opaque
                .push(Item::new(world_from_object, surface.clone(), OBJECT));
            drawing.ghost.push(Item::new(
                env.episode.world_from_goal,
                surface.clone(),
                GHOST,
            ));
        }
        if let Some(mark) = mark {
            let normal = mark.normal.try_normalize().unwrap_or(Vector::Z);
            drawing.opaque.push(Item::new(
                Pose::from_translation(mark.point),
                SharedShape::ball(MARKER_RADIUS),
                MARKER,
            ));
            let centre = mark.point + normal * (MARKER_STALK / 2.0);
            let along_y = Rotation::from_rotation_arc(Vector::Y, normal);
            drawing.opaque.push(Item::new(
                Pose::from_parts(centre, along_y),
                SharedShape::capsule_y(MARKER_STALK / 2.0, MARKER_RADIUS * 0.35),
                MARKER,
            ));
        }
        drawing
    }
}

/// The picture of `scene` from its plan's view; an error when the plan has no view.
pub fn render_scene(scene: &Scene) -> Result<RgbPicture, BuildError> {
    let view = scene.config.sim.view.as_ref().ok_or_else(|| {
        BuildError::Invalid(
            "the plan has no view (`sim.view` is null): nothing to render from".into(),
        )
    })?;
    Ok(Drawing::of_scene(scene)?.render(&Camera::for_picture(view)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_in_front_of_the_camera_fills_the_centre() {
        let camera = Camera {
            fx: 100.0,
            fy: 100.0,
            cx: 31.5,
            cy: 23.5,
            width: 64,
            height: 48,
            world_from_camera: Pose::IDENTITY,
        };
        let drawing = Drawing {
            opaque: vec![Item::new(
                Pose::from_translation(Vector::new(0.0, 0.0, 1.0)),
                SharedShape::cuboid(0.1, 0.1, 0.1),
                OBJECT,
            )],
            ghost: vec![],
        };
        let picture = drawing.render(&camera);
        assert_eq!(picture.pixels.len(), 64 * 48 * 3);
        let at = |u: usize, v: usize| &picture.pixels[(v * 64 + u) * 3..(v * 64 + u) * 3 + 3];
        let sky = SKY.map(|c| (c * 255.0).round() as u8);
        assert_ne!(at(32, 24), sky.as_slice());
        assert_eq!(at(0, 0), sky.as_slice());
    }
}
