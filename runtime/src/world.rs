//! The scene of a variant, built once from the plan ([`Scene`], immutable, shared by every env),
//! and one rapier world per env built from it ([`World`]).
//!
//! # Layout: one world per env
//!
//! Measured with `cargo run --release -p zerobot-runtime --example layout` (slide_bowl: bowl hull
//! on the table box and the gripper at home, 256 envs, one thread, 200 steps, this 2-core machine
//! while other jobs kept its load near 4, so figures vary ±30 % between runs): one
//! `PhysicsWorld` per env 23.2 / 31.9 µs per env-step (two runs); 16 worlds of 16 envs spaced
//! 2 m apart 17.2 / 25.7 µs; one world of all 256 16.4 / 24.9 µs. A shared world saves rapier's
//! per-step fixed cost (~6 µs: pipeline stages, island and broad-phase bookkeeping), about a
//! quarter here. It is still one world per env, because everything else the runtime does is per
//! env: a reset rebuilds one world so that an episode depends on its seed only; snapshot and
//! restore clone one world's sets bit-exactly (in a shared world they would drag every other
//! env along); an env that turns NaN cannot disturb another; and rayon spreads whole worlds over
//! threads with no sharing. rapier's own `parallel` feature stays off: the parallelism is across
//! envs. If the fixed cost ever dominates, group envs per thread, not per world.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::*;
use zerobot_plan::{LinkGeometry, SimConfig, TrainConfig};

use crate::articulation::{ArticulationHandles, ArticulationModel};
use crate::error::BuildError;
use crate::gripper::{GripperHandles, GripperModel};
use crate::math::{pose_from_plan, vec3_from_f64};
use crate::shapes::{Mesh, background_shape, clean_convex_hull};
use zerobot_plan::hulls::read_hulls;

/// Everything a vector env is built from: one variant of a plan, with the directories its paths
/// are relative to.
#[derive(Debug, Clone)]
pub struct EnvConfig {
    pub sim: SimConfig,
    pub train: TrainConfig,
    /// The plan's directory: object asset paths are relative to it.
    pub plan_dir: PathBuf,
    /// `plan_dir.join(plan.base_dir)`: task-file paths (background meshes, URDFs) are relative to it.
    pub base_dir: PathBuf,
}

impl EnvConfig {
    /// The variant `variant` of `plan`, whose `plan.json` lies in `plan_dir`.
    pub fn from_plan(
        plan: &zerobot_plan::Plan,
        plan_dir: &Path,
        variant: &str,
    ) -> Result<EnvConfig, BuildError> {
        let found = plan
            .variants
            .iter()
            .find(|v| v.name == variant)
            .ok_or_else(|| BuildError::UnknownVariant {
                name: variant.to_string(),
                available: plan
                    .variants
                    .iter()
                    .map(|v| v.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
        Ok(EnvConfig {
            sim: found.sim.clone(),
            train: found.train.clone(),
            plan_dir: plan_dir.to_path_buf(),
            base_dir: plan_dir.join(&plan.base_dir),
        })
    }
}

/// The free object: a dynamic compound of convex hulls.
#[derive(Debug, Clone)]
pub struct ObjectModel {
    /// Convex pieces in the object frame, each with its share of the mass (by volume).
    pub pieces: Vec<(SharedShape, f32)>,
    /// Each piece's mass properties, computed once per scene (see [`collider_mass_properties`]).
    pub piece_properties: Vec<MassProperties>,
    /// What the world simulates: one collider of all the pieces (a compound when there are
    /// several) with their summed mass properties. See [`one_collider`].
    pub collider: (SharedShape, MassProperties),
    pub friction: f32,
    pub restitution: f32,
}

impl ObjectModel {
    pub fn new(pieces: Vec<(SharedShape, f32)>, friction: f32, restitution: f32) -> ObjectModel {
        let piece_properties = pieces
            .iter()
            .map(|(shape, mass)| collider_mass_properties(shape, Some(*mass)))
            .collect::<Vec<MassProperties>>();
        let shape = one_collider(
            pieces
                .iter()
                .map(|(shape, _)| (Pose::IDENTITY, shape.clone())),
        );
        let collider = (shape, piece_properties.iter().copied().sum());
        ObjectModel {
            pieces,
            piece_properties,
            collider,
            friction,
            restitution,
        }
    }
}

/// One collider shape for a body's convex pieces: the piece itself when there is one, else a
/// compound of them.
///
/// One collider, not one per piece, because rapier clusters the contact manifolds of a collider
/// pair that share a normal (`IntegrationParameters::contact_clustering`): a bowl of 16 pieces
/// resting on the table is then solved with at most 4 contact points per contact plane instead
/// of up to 4 per piece touching it, and the broad phase tracks one box instead of 16. Measured
/// on slide_bowl (docs/benchmarks.md, "One collider per body"; medians of 3 runs): +42 % physics
/// steps/s on the scripted push, +85 % with random contact actions, and the time to the confirmed
/// threshold about halved (seeds 0-2), with final success as high or higher.
pub fn one_collider(pieces: impl IntoIterator<Item = (Pose, SharedShape)>) -> SharedShape {
    let mut pieces: Vec<(Pose, SharedShape)> = pieces.into_iter().collect();
    match pieces.len() {
        1 if pieces[0].0 == Pose::IDENTITY => pieces.remove(0).1,
        _ => SharedShape::compound(pieces),
    }
}

/// A collider's mass properties exactly as rapier computes them when the collider is inserted
/// (`Some(mass)`: `ColliderBuilder::mass`, unit density rescaled to the mass; `None`: the default
/// unit density), to hand over with `ColliderBuilder::mass_properties`. Computed once per scene:
/// rapier would integrate the convex piece's triangles again at every world build, that is at
/// every episode's reset (13 % of a contact-rich benchmark run, docs/benchmarks.md).
pub fn collider_mass_properties(shape: &SharedShape, mass: Option<f32>) -> MassProperties {
    match mass {
        None => shape.mass_properties(1.0),
        Some(mass) if mass != 0.0 => {
            let mut props = shape.mass_properties(1.0);
            props.set_mass(mass, true);
            props
        }
        Some(_) => MassProperties::default(),
    }
}

#[derive(Debug, Clone)]
pub struct BackgroundModel {
    pub shape: SharedShape,
    pub world_from_shape: Pose,
    pub friction: f32,
}

/// A variant's scene, built once: shapes are `Arc`s, so every env's world shares them.
#[derive(Debug, Clone)]
pub struct Scene {
    pub config: EnvConfig,
    /// `None` when the scene is articulated: the articulation is the object then.
    pub object: Option<ObjectModel>,
    /// The object's surface in its frame (flow points are sampled on it). Empty when the plan
    /// gives no object mesh (an articulation without real2sim assets).
    pub object_surface: Mesh,
    /// The object's nominal initial pose (before the reset's randomisation).
    pub world_from_object: Pose,
    pub background: Vec<BackgroundModel>,
    pub gripper: GripperModel,
    pub articulation: Option<ArticulationModel>,
    /// The part the task moves: its surface ([`Scene::part_surface`]) carries the flow points and
    /// the contact candidates.
    pub part: Part,
    /// The tracked link's surface in the link frame when the part is a link; empty otherwise.
    link_surface: Mesh,
    pub integration: IntegrationParameters,
    pub gravity: Vector,
}

/// The part of the scene the task moves, whose surface the goal flow and the contact sampler use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part {
    /// The rigid object (or, for an articulation without a joint goal, its root).
    Object,
    /// A link of the articulation moved by the tracked joint (the plan's tracked link), with the
    /// joint value the goal asks for: the flow goes to where the link is at that value.
    Link { link: usize, joint_goal: f32 },
}

/// The object's convex pieces: the plan's convex decomposition (`assets.hulls`, read with the
/// compiler's `read_hulls`) when it names one, else the single convex hull of the metric mesh
/// (exact for convex objects, a filled-in bowl otherwise). Each piece gets its share of the mass
/// by volume.
fn object_pieces(
    mesh: &Mesh,
    mesh_path: &Path,
    hulls_path: Option<&Path>,
    mass: f32,
) -> Result<Vec<(SharedShape, f32)>, BuildError> {
    let hulls = match hulls_path {
        Some(path) => hull_shapes(path)?,
        None => vec![mesh.convex_hull(mesh_path)?],
    };
    let volumes: Vec<f32> = hulls
        .iter()
        .map(|h| h.mass_properties(1.0).mass().max(1e-12))
        .collect();
    let total: f32 = volumes.iter().sum();
    Ok(hulls
        .into_iter()
        .zip(volumes)
        .map(|(h, v)| (h, mass * v / total))
        .collect())
}

/// The convex pieces of a hull file (the compiler's `read_hulls`), at least one. A sliver
/// piece with no volume carries nothing and is skipped, as the mesh path does.
pub(crate) fn hull_shapes(path: &Path) -> Result<Vec<SharedShape>, BuildError> {
    let read = read_hulls(path).map_err(|e| BuildError::Mesh {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let shapes: Vec<SharedShape> = read
        .iter()
        .filter_map(|hull| {
            let points: Vec<Vector> = hull.vertices.iter().map(|&v| vec3_from_f64(v)).collect();
            clean_convex_hull(&points)
        })
        .collect();
    if shapes.is_empty() {
        return Err(BuildError::DegenerateHull {
            path: path.to_path_buf(),
        });
    }
    Ok(shapes)
}

impl Scene {
    pub fn build(config: &EnvConfig) -> Result<Arc<Scene>, BuildError> {
        let sim = &config.sim;
        if !(sim.physics_dt > 0.0 && sim.substeps > 0 && sim.solver_iterations > 0) {
            return Err(BuildError::Invalid(
                "physics_dt, substeps and solver_iterations must be positive".into(),
            ));
        }
        let object_body = &sim.object;
        let mut object_surface = Mesh::default();
        let mut world_from_object = Pose::IDENTITY;
        let mut object = None;
        if let Some(assets) = &object_body.assets {
            let mesh_path = config.plan_dir.join(&assets.mesh);
            object_surface = Mesh::load(&mesh_path, 1.0)?;
            world_from_object = pose_from_plan(&assets.world_from_object);
            if sim.articulation.is_none() {
                let hulls_path =
                    (!assets.hulls.is_empty()).then(|| config.plan_dir.join(&assets.hulls));
                object = Some(ObjectModel::new(
                    object_pieces(
                        &object_surface,
                        &mesh_path,
                        hulls_path.as_deref(),
                        object_body.mass as f32,
                    )?,
                    object_body.friction as f32,
                    object_body.restitution as f32,
                ));
            }
        } else if sim.articulation.is_none() {
            return Err(BuildError::MissingObjectAssets);
        }
        let articulation = match &sim.articulation {
            Some(a) => {
                let parts = match (a.geometry, &object_body.assets) {
                    (LinkGeometry::Urdf, _) => None,
                    (LinkGeometry::Fitted, Some(assets)) if !assets.links.is_empty() => {
                        Some((assets.links.as_slice(), config.plan_dir.as_path()))
                    }
                    (LinkGeometry::Fitted, _) => return Err(BuildError::MissingLinkParts),
                };
                let model = ArticulationModel::load(
                    a,
                    &config.base_dir,
                    object_body.friction as f32,
                    parts,
                )?;
                world_from_object = model.links[model.root].world_from_link_at_rest;
                Some(model)
            }
            None => None,
        };
        // An articulated task with a joint goal moves the tracked link (the door), not the body:
        // the flow and the contacts go there. The articulation's parameters (its segmentation
        // into links) are given, as in the paper.
        let (part, link_surface) = match (&articulation, config.train.success.joint_at_least) {
            (Some(model), Some(goal)) if model.moved_by_tracked_joint(model.tracked_link) => {
                let joint = &model.joints[model.tracked_joint];
                let goal = match joint.limits {
                    Some([lower, upper]) => (goal as f32).clamp(lower, upper),
                    None => goal as f32,
                };
                (
                    Part::Link {
                        link: model.tracked_link,
                        joint_goal: goal,
                    },
                    Mesh::of_shapes(&model.links[model.tracked_link].shapes),
                )
            }
            _ => (Part::Object, Mesh::default()),
        };
        let mut background = Vec::with_capacity(sim.background.len());
        for body in &sim.background {
            let (shape, body_from_shape) = background_shape(&body.shape, &config.base_dir)?;
            background.push(BackgroundModel {
                shape,
                world_from_shape: pose_from_plan(&body.world_from_body) * body_from_shape,
                friction: body.friction as f32,
            });
        }
        let gravity = vec3_from_f64(sim.gravity);
        if let Some(model) = &object {
            world_from_object = clear_of_background(model, &background, world_from_object, gravity);
        }
        let gripper = GripperModel::load(&sim.gripper, &config.base_dir)?;
        let mut integration = IntegrationParameters {
            dt: sim.physics_dt as f32,
            ..IntegrationParameters::default()
        };
        integration.num_solver_iterations = sim.solver_iterations as usize;
        // rapier 0.36 keeps a pair's contacts while it moved less than this (default 5 cm, tuned
        // for metre-sized game objects); a 16 cm bowl then rests on stale points, rocks and
        // creeps 5 cm in 5 s. 1 mm: 0.3 mm of settling, then asleep.
        integration.normalized_contact_recycle_distance = 1e-3;
        // rapier's contacts are springs (default 30 Hz). Against a 70 N finger motor that is
        // mush: the fingers sank 3 cm into the can and squeezed it out. 120 Hz (with the
        // fingers' reflected mass, see `gripper::MIN_FINGER_MASS`) leaves ~1 mm.
        integration.contact_softness.natural_frequency = 120.0;
        // rapier 0.36 sweeps every fast dynamic body (CCD) whether or not it asked for it: a
        // fingertip moving with the palm is "fast" against its thinnest extent. Off unless the
        // plan asks (`sim.ccd`): at the palm's speeds speculative contacts catch every approach,
        // the scripted push is bit-identical either way, the sweeps were about a quarter of its
        // step, and slide_bowl learns as fast or faster without them over 5 seeds
        // (docs/benchmarks.md, "The allocator and CCD").
        if !sim.ccd {
            integration.max_ccd_substeps = 0;
        }
        Ok(Arc::new(Scene {
            config: config.clone(),
            object,
            object_surface,
            world_from_object,
            background,
            gripper,
            articulation,
            part,
            link_surface,
            integration,
            gravity,
        }))
    }
}

/// At most this far (metres) is an object lifted out of the background.
pub const MAX_LIFT: f32 = 0.03;

/// `world_from_object` raised against gravity by the least height (to 0.1 mm, at most
/// [`MAX_LIFT`]) at which none of the object's convex pieces overlaps a background shape.
///
/// A fitted mesh that is a few percent too large (an image-to-3D model's size or proportion
/// error, which ICP against a partial view cannot see) has its unseen bottom below the table:
/// the fitted `typical` stand-ins' lowest points lay 8–19 mm below the fitted reference's (book
/// 8.4, bottle 10.4, can 10.6, bowl 12.0, tumbler 19.3 mm), and the solver's push-out made every
/// episode start with the object jumping. The real system places
/// the object on its support the same way. An overlap that lifting by [`MAX_LIFT`] does not
/// clear (the object embedded sideways in a wall) is left as it is; the pose is unchanged when
/// nothing overlaps.
pub fn clear_of_background(
    object: &ObjectModel,
    background: &[BackgroundModel],
    world_from_object: Pose,
    gravity: Vector,
) -> Pose {
    let up = if gravity.length() > 1e-6 {
        -gravity.normalize()
    } else {
        Vector::Z
    };
    let lifted = |height: f32| Pose::from_translation(up * height) * world_from_object;
    let overlaps = |height: f32| {
        let pose = lifted(height);
        object.pieces.iter().any(|(piece, _)| {
            background.iter().any(|b| {
                rapier3d::parry::query::intersection_test(
                    &pose,
                    piece.as_ref(),
                    &b.world_from_shape,
                    b.shape.as_ref(),
                )
                .is_ok_and(|hit| hit.intersecting)
            })
        })
    };
    if !overlaps(0.0) || overlaps(MAX_LIFT) {
        return world_from_object;
    }
    let (mut low, mut high) = (0.0f32, MAX_LIFT);
    while high - low > 1e-4 {
        let middle = 0.5 * (low + high);
        if overlaps(middle) {
            low = middle;
        } else {
            high = middle;
        }
    }
    lifted(high)
}

impl Scene {
    /// The surface of the scene's [`Part`] in its own frame: the object's, or the tracked link's.
    pub fn part_surface(&self) -> &Mesh {
        match self.part {
            Part::Object => &self.object_surface,
            Part::Link { .. } => &self.link_surface,
        }
    }
}

/// What collides with a teleported gripper, by kind (for the refusal's message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColliderRole {
    Object,
    Background,
    Articulation,
    Gripper,
}

/// One env's rapier world and the handles into it.
pub struct World {
    pub physics: PhysicsWorld,
    pub object: Option<RigidBodyHandle>,
    pub gripper: GripperHandles,
    pub articulation: Option<ArticulationHandles>,
    /// Every non-gripper collider with its role.
    pub obstacles: Vec<(ColliderHandle, ColliderRole)>,
}

impl World {
    /// A world of `scene` with the object at `world_from_object`, the gripper's palm at
    /// `world_from_palm` with its fingers at `q`.
    pub fn build(scene: &Scene, world_from_object: Pose, world_from_palm: Pose, q: f32) -> World {
        let mut physics = PhysicsWorld::new();
        physics.gravity = scene.gravity;
        physics.integration_parameters = scene.integration;
        let mut obstacles = Vec::new();
        let ground = physics.insert_body(RigidBodyBuilder::fixed());
        for body in &scene.background {
            let handle = physics.insert_collider(
                ColliderBuilder::new(body.shape.clone())
                    .position(body.world_from_shape)
                    .friction(body.friction),
                Some(ground),
            );
            obstacles.push((handle, ColliderRole::Background));
        }
        let object = scene.object.as_ref().map(|model| {
            let body = physics.insert_body(RigidBodyBuilder::dynamic().pose(world_from_object));
            let (shape, props) = &model.collider;
            let handle = physics.insert_collider(
                ColliderBuilder::new(shape.clone())
                    .mass_properties(*props)
                    .friction(model.friction)
                    .restitution(model.restitution),
                Some(body),
            );
            obstacles.push((handle, ColliderRole::Object));
            body
        });
        let articulation = scene.articulation.as_ref().map(|model| {
            let handles = model.insert(&mut physics);
            for &link in &handles.links {
                if let Some(body) = physics.bodies.get(link) {
                    for &c in body.colliders() {
                        obstacles.push((c, ColliderRole::Articulation));
                    }
                }
            }
            handles
        });
        let gripper = scene.gripper.insert(&mut physics, world_from_palm, q);
        World {
            physics,
            object,
            gripper,
            articulation,
            obstacles,
        }
    }

    pub fn object_pose(&self, scene: &Scene) -> Pose {
        match (&self.object, &scene.articulation, &self.articulation) {
            (Some(h), _, _) => self
                .physics
                .bodies
                .get(*h)
                .map_or(Pose::IDENTITY, |b| *b.position()),
            (None, Some(model), Some(handles)) => model.root_pose(&self.physics, handles),
            _ => Pose::IDENTITY,
        }
    }

    /// The pose of the scene's [`Part`]: the object's, or the tracked link's.
    pub fn part_pose(&self, scene: &Scene) -> Pose {
        match (scene.part, &self.articulation) {
            (Part::Link { link, .. }, Some(handles)) => self
                .physics
                .bodies
                .get(handles.links[link])
                .map_or(Pose::IDENTITY, |b| *b.position()),
            _ => self.object_pose(scene),
        }
    }

    /// Where the scene's [`Part`] should go given the object's goal `world_from_goal`: that goal
    /// for the object; for a link, its pose with the tracked joint at the goal value.
    pub fn part_goal(&self, scene: &Scene, world_from_goal: Pose) -> Pose {
        match (scene.part, &scene.articulation, &self.articulation) {
            (Part::Link { link, joint_goal }, Some(model), Some(handles)) => {
                model.link_pose_at_joint(&self.physics, handles, link, joint_goal)
            }
            _ => world_from_goal,
        }
    }

    /// World-space centre of mass of the object (of the articulation's root when articulated).
    pub fn object_com(&self, scene: &Scene) -> Vector {
        let handle = self.object.or_else(|| {
            let model = scene.articulation.as_ref()?;
            self.articulation.as_ref().map(|h| h.links[model.root])
        });
        handle
            .and_then(|h| self.physics.bodies.get(h))
            .map_or(Vector::ZERO, |b| b.center_of_mass())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube_object(half: f32) -> ObjectModel {
        ObjectModel::new(vec![(SharedShape::cuboid(half, half, half), 1.0)], 0.5, 0.0)
    }

    /// A table top at z = 0 (a 2 cm slab) and a wall whose face is at x = 0.2.
    fn table_and_wall() -> Vec<BackgroundModel> {
        vec![
            BackgroundModel {
                shape: SharedShape::cuboid(0.5, 0.5, 0.01),
                world_from_shape: Pose::from_translation(Vector::new(0.0, 0.0, -0.01)),
                friction: 0.5,
            },
            BackgroundModel {
                shape: SharedShape::cuboid(0.05, 0.5, 0.3),
                world_from_shape: Pose::from_translation(Vector::new(0.25, 0.0, 0.3)),
                friction: 0.5,
            },
        ]
    }

    const GRAVITY: Vector = Vector::new(0.0, 0.0, -9.81);

    /// A 4 cm cube made of eight 2 cm cubes, each a convex piece of 25 g.
    fn eight_piece_cube() -> ObjectModel {
        let mut pieces = Vec::new();
        for corner in 0..8 {
            let [x, y, z] = [corner & 1, (corner >> 1) & 1, corner >> 2].map(|b| b as f32 - 0.5);
            let points: Vec<Vector> = (0..8)
                .map(|k| {
                    let [a, b, c] = [k & 1, (k >> 1) & 1, k >> 2].map(|b| b as f32 - 0.5);
                    Vector::new(0.02 * (x + a), 0.02 * (y + b), 0.02 * (z + c))
                })
                .collect();
            let Some(piece) = SharedShape::convex_hull(&points) else {
                panic!("a cube's hull");
            };
            pieces.push((piece, 0.025));
        }
        ObjectModel::new(pieces, 0.8, 0.0)
    }

    #[test]
    fn a_body_of_many_pieces_is_one_collider_with_their_mass() {
        let object = eight_piece_cube();
        let (shape, props) = &object.collider;
        let Some(compound) = shape.as_compound() else {
            panic!("eight pieces make a compound");
        };
        assert_eq!(compound.shapes().len(), 8);
        assert!((props.mass() - 0.2).abs() < 1e-6, "mass {}", props.mass());
        // The pieces' centre of mass is the cube's centre; the inertia that of a 4 cm cube.
        assert!(props.local_com.length() < 1e-6, "com {:?}", props.local_com);
        let expected = 0.2 * (0.04f32 * 0.04 + 0.04 * 0.04) / 12.0;
        let inertia = props.principal_inertia();
        for k in 0..3 {
            assert!(
                (inertia[k] - expected).abs() < 1e-3 * expected,
                "{inertia:?}"
            );
        }
        // One piece stays itself: nothing to cluster.
        let single = cube_object(0.02);
        assert!(single.collider.0.as_compound().is_none());
    }

    #[test]
    fn a_many_piece_body_rests_on_its_support() {
        let object = eight_piece_cube();
        let mut physics = PhysicsWorld::new();
        physics.gravity = GRAVITY;
        physics.integration_parameters.dt = 0.005;
        physics
            .integration_parameters
            .normalized_contact_recycle_distance = 1e-3;
        let ground = physics.insert_body(RigidBodyBuilder::fixed());
        physics.insert_collider(
            ColliderBuilder::cuboid(0.5, 0.5, 0.01)
                .translation(Vector::new(0.0, 0.0, -0.01))
                .friction(0.8),
            Some(ground),
        );
        let start = Pose::from_translation(Vector::new(0.0, 0.0, 0.0205));
        let body = physics.insert_body(RigidBodyBuilder::dynamic().pose(start));
        let (shape, props) = &object.collider;
        physics.insert_collider(
            ColliderBuilder::new(shape.clone())
                .mass_properties(*props)
                .friction(0.8),
            Some(body),
        );
        for _ in 0..400 {
            physics.step();
        }
        let Some(end) = physics.bodies.get(body).map(|b| *b.position()) else {
            panic!("the body is there");
        };
        let moved = end.translation - start.translation;
        assert!(moved.z.abs() < 1.5e-3, "settled {} m", moved.z);
        assert!(moved.x.hypot(moved.y) < 1e-4, "slid {moved:?}");
        assert!(
            end.rotation.to_scaled_axis().length() < 1e-3,
            "tilted {}",
            end.rotation.to_scaled_axis().length()
        );
    }

    #[test]
    fn an_object_sunk_into_its_support_is_lifted_onto_it() {
        let object = cube_object(0.03);
        // 6 mm into the table.
        let sunk = Pose::from_translation(Vector::new(0.0, 0.0, 0.024));
        let placed = clear_of_background(&object, &table_and_wall(), sunk, GRAVITY);
        let bottom = placed.translation.z - 0.03;
        assert!((0.0..=2e-4).contains(&bottom), "bottom at {bottom}");
        assert_eq!(placed.translation.x, 0.0);
        assert_eq!(placed.translation.y, 0.0);
    }

    #[test]
    fn a_clear_or_walled_in_object_is_left_where_it_is() {
        let object = cube_object(0.03);
        let above = Pose::from_translation(Vector::new(0.0, 0.0, 0.05));
        assert_eq!(
            clear_of_background(&object, &table_and_wall(), above, GRAVITY),
            above
        );
        // 1 cm into the wall: lifting cannot clear it, so nothing moves.
        let in_wall = Pose::from_translation(Vector::new(0.18, 0.0, 0.1));
        assert_eq!(
            clear_of_background(&object, &table_and_wall(), in_wall, GRAVITY),
            in_wall
        );
    }
}
