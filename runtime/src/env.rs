//! One environment: a world, its episode bookkeeping, and the control step (clamped end-effector
//! delta on the kinematic palm, interpolated over the physics substeps, finger motors ramped).

use std::sync::{Arc, OnceLock};

use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::query;
use rapier3d::prelude::*;

use crate::error::{BuildError, EnvError};
use crate::gripper::GripperCommand;
use crate::math::{SplitMix64, clamp_norm, pose_from_plan, pose_is_finite, rotation_from_rotvec};
use crate::reward::{FlowPoints, Progress, is_success};
use crate::state::{State, StateLayout, StateValues};
use crate::transfer::{FINAL_SETTLE_S, Judge, Perception, TRACKER_STREAM};
use crate::world::{ColliderRole, EnvConfig, Scene, World};

/// The gripper's collision shapes at one pose, each with its world bounding box widened by the
/// teleport margin: the test behind a teleport and the contact sampler's filter.
struct GripperAt {
    shapes: Vec<GripperShapeAt>,
}

/// One of the gripper's collision shapes at its world pose: its bounding box widened by the
/// teleport margin and, for a box, the box itself widened so (the second test, tighter than the
/// bounding boxes when either shape is turned).
struct GripperShapeAt {
    pose: Pose,
    shape: SharedShape,
    aabb: rapier3d::parry::bounding_volume::Aabb,
    widened_box: Option<rapier3d::parry::shape::Cuboid>,
}

impl GripperAt {
    fn new(context: &EnvContext, world_from_palm: &Pose, q: f32) -> GripperAt {
        // A little wider than the margin, so that rounding in the boxes can only send a pair
        // on to the exact query, never skip one that is within the margin.
        let widen = TELEPORT_MARGIN * 1.01 + 1e-6;
        let shapes = context
            .scene
            .gripper
            .world_shapes(world_from_palm, q)
            .into_iter()
            .map(|(pose, shape)| {
                let aabb = shape.compute_aabb(&pose).loosened(widen);
                let widened_box = shape.as_cuboid().map(|c| {
                    rapier3d::parry::shape::Cuboid::new(c.half_extents + Vector::splat(widen))
                });
                GripperShapeAt {
                    pose,
                    shape,
                    aabb,
                    widened_box,
                }
            })
            .collect();
        GripperAt { shapes }
    }

    /// Whether a gripper shape comes within [`TELEPORT_MARGIN`] of `obstacle`. Boxes first: world
    /// bounding boxes, then (for a box-shaped gripper part) the part's box widened by the margin
    /// against the obstacle's own bounding box turned with it; boxes further apart than the
    /// margin hold shapes further apart than it. The turned boxes pass 42 % of the pairs the
    /// world boxes pass (slide_bowl's candidates), and they also refuse parry's false alarms:
    /// its contact query reported ~100 of 330,000 candidates penetrating that its distance
    /// query puts 5–7 mm apart. Then parry's boolean intersection test: a part that overlaps
    /// the obstacle is refused at the first triangle or piece it overlaps, without the
    /// penetration depth (EPA) that the contact query computes for every overlapping triangle in
    /// range (that depth was 60 % of pull_from_shelf's training profile: the gripper in the
    /// shelf's triangle mesh). Then, for a part that overlaps nothing, parry's contact query,
    /// whose distance is checked too: its GJK may return the closest points of a pair further
    /// apart than the prediction asked for (measured: 4–14 mm for a 2 mm margin, refusing valid
    /// contacts). Neither query is exact on a box against a 64-vertex piece: an exact separating
    /// axis test over slide_bowl's first 125,000 pairs found 89 pairs that the contact query
    /// passed overlapping the piece, by up to 9.7 mm (the intersection test refuses them), and
    /// 612 that the intersection test refuses more than 2 mm clear of it (docs/benchmarks.md,
    /// "The sampler's collision test"). An unsupported shape pair counts as touching: refusing
    /// is the safe side.
    fn near(&self, obstacle: &Obstacle) -> bool {
        self.shapes.iter().any(|gripper| {
            gripper.aabb.intersects(&obstacle.aabb)
                && gripper.widened_box.as_ref().is_none_or(|widened| {
                    query::intersection_test(
                        &gripper.pose,
                        widened,
                        &obstacle.box_pose,
                        &obstacle.local_box,
                    )
                    .map_or(true, |i| i.intersecting)
                })
                && (query::intersection_test(
                    &gripper.pose,
                    gripper.shape.as_ref(),
                    &obstacle.pose,
                    obstacle.shape.as_ref(),
                )
                .map_or(true, |i| i.intersecting)
                    || query::contact(
                        &gripper.pose,
                        gripper.shape.as_ref(),
                        &obstacle.pose,
                        obstacle.shape.as_ref(),
                        TELEPORT_MARGIN,
                    )
                    .map_or(true, |c| c.is_some_and(|c| c.dist <= TELEPORT_MARGIN)))
        })
    }
}

/// One shape a teleported gripper must keep clear of, at its pose, with its world bounding box.
struct Obstacle {
    pose: Pose,
    shape: SharedShape,
    aabb: rapier3d::parry::bounding_volume::Aabb,
    /// The shape's bounding box in its own frame, as a box at `box_pose`: tighter than `aabb`
    /// when the shape is turned.
    local_box: rapier3d::parry::shape::Cuboid,
    box_pose: Pose,
    role: ColliderRole,
}

impl Obstacle {
    fn new(pose: Pose, shape: SharedShape, role: ColliderRole) -> Obstacle {
        let aabb = shape.compute_aabb(&pose);
        let local = shape.compute_local_aabb();
        Obstacle {
            pose,
            local_box: rapier3d::parry::shape::Cuboid::new(local.half_extents()),
            box_pose: pose * Pose::from_translation(local.center()),
            shape,
            aabb,
            role,
        }
    }
}

/// What a teleport is tested against at one instant, each shape's bounding box computed once:
/// a contact decision tests hundreds of candidate gripper poses against the same obstacles (the
/// boxes of convex pieces with hundreds of vertices were a quarter of a training's time when
/// recomputed per candidate).
pub struct Obstacles {
    items: Vec<Obstacle>,
}

impl Obstacles {
    /// The role of the first obstacle, in order, within [`TELEPORT_MARGIN`] of the gripper at
    /// `world_from_palm` with its fingers at `q`.
    pub fn first_near(
        &self,
        context: &EnvContext,
        world_from_palm: &Pose,
        q: f32,
    ) -> Option<ColliderRole> {
        let gripper = GripperAt::new(context, world_from_palm, q);
        self.items
            .iter()
            .find(|obstacle| gripper.near(obstacle))
            .map(|obstacle| obstacle.role)
    }

    /// Whether any obstacle is within [`TELEPORT_MARGIN`] of the gripper there.
    pub fn blocked(&self, context: &EnvContext, world_from_palm: &Pose, q: f32) -> bool {
        self.first_near(context, world_from_palm, q).is_some()
    }
}

/// Physics steps the object is left to settle after its drop, before the episode starts.
pub const SETTLE_STEPS: u32 = 20;
/// A teleported gripper closer than this to the object or the background is refused, metres.
pub const TELEPORT_MARGIN: f32 = 0.002;
/// Height of the default home pose (palm origin) above the object's origin, metres.
pub const HOME_HEIGHT: f32 = 0.3;

/// One control step's command: a 6-D end-effector delta and the gripper command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Action {
    /// Translation of the tool centre point, world frame, metres; clamped in length to the
    /// plan's `max_step_translation`.
    pub translation: [f32; 3],
    /// Rotation about the tool centre point as an axis-angle vector in the world frame, radians;
    /// clamped in angle to `max_step_rotation`.
    pub rotation: [f32; 3],
    /// Close (`true`) or open the fingers.
    pub close: bool,
}

impl Action {
    pub fn is_finite(&self) -> bool {
        self.translation
            .iter()
            .chain(&self.rotation)
            .all(|v| v.is_finite())
    }
}

/// What every env of a vector env shares: the scene, the state layout, the flow points, and
/// how the policy perceives the object and when success is judged.
#[derive(Debug, Clone)]
pub struct EnvContext {
    /// The physics: in the transfer evaluation, the real-object stand-in's.
    pub scene: Arc<Scene>,
    pub layout: StateLayout,
    /// On the physical object's surface: the reward and the success criteria's mean flow.
    pub flow: FlowPoints,
    /// `Some` in the transfer evaluation: the policy perceives the object through the mesh it
    /// trained on at its tracked pose. `None`: it perceives the simulated object itself.
    pub perception: Option<Perception>,
    pub judge: Judge,
    /// The settled start of an episode whose start has no randomness (see [`SettledStart`]),
    /// filled by the first env that builds it.
    settled: Arc<OnceLock<SettledStart>>,
}

/// The physics of a world right after its drop and settle, with the poses it was built from: a
/// reset without randomisation starts every episode from the same world, so later episodes
/// clone this one instead of building the bodies and stepping the settle again (the same
/// world, bit for bit: the clone holds every set the step reads, as [`Snapshot`] does).
struct SettledStart {
    world_from_object: Pose,
    world_from_palm: Pose,
    sets: PhysicsSets,
    object: Option<RigidBodyHandle>,
    gripper: crate::gripper::GripperHandles,
    articulation: Option<crate::articulation::ArticulationHandles>,
    obstacles: Vec<(ColliderHandle, ColliderRole)>,
}

impl std::fmt::Debug for SettledStart {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SettledStart")
            .field("world_from_object", &self.world_from_object)
            .field("world_from_palm", &self.world_from_palm)
            .finish_non_exhaustive()
    }
}

impl SettledStart {
    fn of(world: &World, world_from_object: Pose, world_from_palm: Pose) -> SettledStart {
        SettledStart {
            world_from_object,
            world_from_palm,
            sets: PhysicsSets::of(&world.physics),
            object: world.object,
            gripper: world.gripper,
            articulation: world.articulation.clone(),
            obstacles: world.obstacles.clone(),
        }
    }

    /// Whether this start was built from exactly these poses.
    fn built_from(&self, world_from_object: &Pose, world_from_palm: &Pose) -> bool {
        let same = |a: &Pose, b: &Pose| {
            a.translation.to_array() == b.translation.to_array()
                && a.rotation.to_array() == b.rotation.to_array()
        };
        same(&self.world_from_object, world_from_object)
            && same(&self.world_from_palm, world_from_palm)
    }

    fn world(&self, scene: &Scene) -> World {
        let mut physics = PhysicsWorld::new();
        physics.gravity = scene.gravity;
        physics.integration_parameters = scene.integration;
        self.sets.put_into(&mut physics);
        World {
            physics,
            object: self.object,
            gripper: self.gripper,
            articulation: self.articulation.clone(),
            obstacles: self.obstacles.clone(),
        }
    }
}

impl EnvContext {
    pub fn new(config: &EnvConfig) -> Result<EnvContext, BuildError> {
        let scene = Scene::build(config)?;
        let layout = StateLayout::new(&config.train.observation)?;
        let flow = FlowPoints::sample(
            scene.part_surface(),
            config.train.reward.flow_points as usize,
        );
        Ok(EnvContext {
            scene,
            layout,
            flow,
            perception: None,
            judge: Judge::AnyStep,
            settled: Arc::default(),
        })
    }

    /// The transfer evaluation's context: physics from `real` (the trained variant's training
    /// settings with the real-object stand-in's object), perception through `perception`.
    pub fn transfer(real: &EnvConfig, perception: Perception) -> Result<EnvContext, BuildError> {
        let mut context = EnvContext::new(real)?;
        context.perception = Some(perception);
        Ok(context)
    }

    pub fn with_judge(mut self, judge: Judge) -> EnvContext {
        self.judge = judge;
        self
    }

    /// The surface the policy's contacts are sampled on: the trained mesh's when perceiving
    /// through it, else the scene's part.
    pub fn perceived_surface(&self) -> &crate::shapes::Mesh {
        match &self.perception {
            Some(p) => p.trained.part_surface(),
            None => self.scene.part_surface(),
        }
    }
}

/// The per-episode values the physics does not hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    pub rng: SplitMix64,
    pub steps: u32,
    pub command: GripperCommand,
    pub world_from_goal: Pose,
    /// Where the scene's part (the object, or the tracked link) should go: the flow's goal.
    pub world_from_part_goal: Pose,
    /// The part's goal as the policy perceives it (what its goal-flow vector points to): the
    /// trained mesh's part goal in the transfer evaluation, else `world_from_part_goal`.
    pub world_from_perceived_goal: Pose,
    /// The object's goal as the state vector shows it: the trained mesh's goal pose in the
    /// transfer evaluation, else `world_from_goal`.
    pub world_from_perceived_object_goal: Pose,
    pub initial_com_height: f32,
    /// The tracker's noise stream and its current error (transfer evaluation only).
    pub tracker: SplitMix64,
    pub tracking_error: (Vector, Rotation),
}

/// An episode's goals, from the object's pose at its start.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Goals {
    world_from_goal: Pose,
    world_from_part_goal: Pose,
    world_from_perceived_goal: Pose,
    world_from_perceived_object_goal: Pose,
}

impl Goals {
    /// The goals of an episode that starts with `world` as it is: the task's relative goal
    /// applied to the object's pose.
    fn of_start(context: &EnvContext, world: &World) -> Goals {
        let scene = &context.scene;
        let start = world.object_pose(scene);
        let relative = pose_from_plan(&scene.config.train.goal);
        let goal_of = |start: Pose| {
            Pose::from_parts(
                start.translation + relative.translation,
                (relative.rotation * start.rotation).normalize(),
            )
        };
        // Perceived through the trained mesh, the goal is the trained mesh's: the task's
        // relative goal applied to its (exact) tracked start, as in the world it trained in; the
        // real object's goal is that same placement of the real object.
        let (world_from_goal, world_from_perceived_goal) = match &context.perception {
            Some(p) => {
                let perceived = goal_of(start * p.real_from_trained);
                (perceived * p.real_from_trained.inverse(), perceived)
            }
            None => (goal_of(start), goal_of(start)),
        };
        let world_from_part_goal = world.part_goal(scene, world_from_goal);
        Goals {
            world_from_goal,
            world_from_part_goal,
            // An articulated part's goal is its link's at the goal joint value: the same
            // kinematics in both worlds, so the same function of the perceived object goal.
            world_from_perceived_goal: if context.perception.is_some() {
                world.part_goal(scene, world_from_perceived_goal)
            } else {
                world_from_part_goal
            },
            world_from_perceived_object_goal: world_from_perceived_goal,
        }
    }
}

/// Where the fingers are, as a robot reports them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fingers {
    /// Each finger body's origin, world frame (what the state vector holds).
    Positions([Vector; 2]),
    /// The finger joints' value (both fingers), metres: the positions follow from the palm.
    Opening(f32),
}

/// What a tracker and a robot report at one moment: the deployed controller's input, written
/// into an env of the trained world (see [`Env::apply_observed`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// The trained mesh's tracked pose (a free object); ignored for an articulation.
    pub world_from_object: Option<Pose>,
    /// An articulation's links, by index into the scene's links: every link's tracked pose.
    pub world_from_links: Vec<Pose>,
    pub world_from_palm: Pose,
    pub fingers: Fingers,
}

/// How one control step of one env ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub reward: f32,
    pub success: bool,
    /// The episode hit `episode_steps`.
    pub truncated: bool,
    /// The state turned NaN or infinite.
    pub non_finite: bool,
    /// The object left the workspace.
    pub left_workspace: bool,
}

impl StepOutcome {
    pub fn done(&self) -> bool {
        self.success || self.truncated || self.non_finite || self.left_workspace
    }
}

/// A bit-exact copy of one env: every set of its rapier world (not the pipelines, which hold
/// only scratch space) and its episode.
#[derive(Clone)]
pub struct Snapshot {
    scene: usize,
    sets: PhysicsSets,
    episode: Episode,
}

/// Every set of a rapier world that a step reads or writes (not the pipelines, which hold only
/// scratch space): what a [`Snapshot`] and a [`SettledStart`] copy.
#[derive(Clone)]
struct PhysicsSets {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    ccd_solver: CCDSolver,
}

impl PhysicsSets {
    fn of(p: &PhysicsWorld) -> PhysicsSets {
        PhysicsSets {
            bodies: p.bodies.clone(),
            colliders: p.colliders.clone(),
            impulse_joints: p.impulse_joints.clone(),
            multibody_joints: p.multibody_joints.clone(),
            islands: p.islands.clone(),
            broad_phase: p.broad_phase.clone(),
            narrow_phase: p.narrow_phase.clone(),
            ccd_solver: p.ccd_solver.clone(),
        }
    }

    fn put_into(&self, p: &mut PhysicsWorld) {
        p.bodies = self.bodies.clone();
        p.colliders = self.colliders.clone();
        p.impulse_joints = self.impulse_joints.clone();
        p.multibody_joints = self.multibody_joints.clone();
        p.islands = self.islands.clone();
        p.broad_phase = self.broad_phase.clone();
        p.narrow_phase = self.narrow_phase.clone();
        p.ccd_solver = self.ccd_solver.clone();
    }
}

pub struct Env {
    pub world: World,
    pub episode: Episode,
}

fn scene_id(scene: &Arc<Scene>) -> usize {
    Arc::as_ptr(scene) as usize
}

impl Env {
    /// A fresh env at the start of an episode drawn from `seed`.
    pub fn new(context: &EnvContext, seed: u64) -> Env {
        let mut rng = SplitMix64::new(seed);
        let (world, episode) = Self::start_episode(context, &mut rng);
        Env { world, episode }
    }

    /// Starts a new episode with the randomness of `rng` (which it advances).
    pub fn reset_with(&mut self, context: &EnvContext, mut rng: SplitMix64) {
        let (world, episode) = Self::start_episode(context, &mut rng);
        self.world = world;
        self.episode = episode;
    }

    /// The world is rebuilt, not edited in place: an episode then depends on its seed only, never
    /// on contacts or warm-start impulses left over from the one before.
    fn start_episode(context: &EnvContext, rng: &mut SplitMix64) -> (World, Episode) {
        let scene = &context.scene;
        let sim = &scene.config.sim;
        let reset = &sim.reset;
        let dx = rng.uniform(-reset.position_xy[0] / 2.0, reset.position_xy[0] / 2.0) as f32;
        let dy = rng.uniform(-reset.position_xy[1] / 2.0, reset.position_xy[1] / 2.0) as f32;
        let yaw = rng.uniform(reset.yaw[0], reset.yaw[1]) as f32;
        let nominal = scene.world_from_object;
        let world_from_object = if scene.object.is_some() {
            Pose::from_parts(
                nominal.translation + Vector::new(dx, dy, reset.drop_height as f32),
                (Rotation::from_rotation_z(yaw) * nominal.rotation).normalize(),
            )
        } else {
            nominal
        };
        // The default home is fixed in the world, above the observed pose: above the randomised
        // one it would tell a Cartesian policy (or an open-loop sequence) where the object is.
        // Perceived through a trained mesh, the home is the one the policy trained with: above
        // the trained mesh's observed pose.
        let home_base = context
            .perception
            .as_ref()
            .map_or(nominal, |p| p.trained.world_from_object);
        let world_from_palm = sim.gripper.home.as_ref().map_or_else(
            || {
                Pose::from_parts(
                    home_base.translation + Vector::Z * HOME_HEIGHT,
                    // Approach axis (+z of the palm) pointing down.
                    Rotation::from_rotation_x(std::f32::consts::PI),
                )
            },
            pose_from_plan,
        );
        let open = scene.gripper.open_value();
        let settle = || {
            let mut world = World::build(scene, world_from_object, world_from_palm, open);
            for _ in 0..SETTLE_STEPS {
                world.physics.step();
            }
            world
        };
        // Without randomness every episode starts from the same settled world (the draws above
        // still advance the episode's stream).
        let fixed_start = reset.position_xy == [0.0, 0.0] && reset.yaw[0] == reset.yaw[1];
        let world = match context.settled.get() {
            Some(start)
                if fixed_start && start.built_from(&world_from_object, &world_from_palm) =>
            {
                start.world(scene)
            }
            _ => {
                let world = settle();
                if fixed_start {
                    let _ = context.settled.set(SettledStart::of(
                        &world,
                        world_from_object,
                        world_from_palm,
                    ));
                }
                world
            }
        };
        let goals = Goals::of_start(context, &world);
        let mut tracker = SplitMix64::for_stream(rng.state(), TRACKER_STREAM);
        let tracking_error = match &context.perception {
            Some(p) => p.noise.draw(&mut tracker),
            None => (Vector::ZERO, Rotation::IDENTITY),
        };
        let episode = Episode {
            rng: *rng,
            steps: 0,
            command: GripperCommand {
                closed: false,
                finger_target: open,
            },
            world_from_goal: goals.world_from_goal,
            world_from_part_goal: goals.world_from_part_goal,
            world_from_perceived_goal: goals.world_from_perceived_goal,
            world_from_perceived_object_goal: goals.world_from_perceived_object_goal,
            initial_com_height: world.object_com(scene).z,
            tracker,
            tracking_error,
        };
        (world, episode)
    }

    /// One control step with a finite action (the vector env checks that). Does not reset.
    pub fn step(&mut self, context: &EnvContext, action: &Action) -> StepOutcome {
        let scene = &context.scene;
        let gripper = &scene.gripper;
        let palm_handle = self.world.gripper.palm;
        self.episode.command.closed = action.close;
        let dt = scene.config.sim.physics_dt as f32;
        for world_from_palm in self.palm_path(context, action) {
            if let Some(palm) = self.world.physics.bodies.get_mut(palm_handle) {
                palm.set_next_kinematic_position(world_from_palm);
            }
            gripper.advance_fingers(
                &mut self.world.physics,
                &self.world.gripper,
                &mut self.episode.command,
                dt,
            );
            self.world.physics.step();
        }
        self.episode.steps += 1;
        if let Judge::AtEnd {
            horizon,
            settle: true,
        } = context.judge
            && self.episode.steps >= horizon
        {
            self.settle(context);
        }
        if let Some(p) = &context.perception {
            self.episode.tracking_error = p.noise.draw(&mut self.episode.tracker);
        }
        self.outcome(context)
    }

    /// Where the palm is put at each physics step of `action` (its kinematic targets): the tool
    /// centre point moved by the action's clamped delta, linearly in position and by slerp in
    /// rotation, over the control step's substeps.
    pub fn palm_path(
        &self,
        context: &EnvContext,
        action: &Action,
    ) -> impl Iterator<Item = Pose> + use<> {
        let scene = &context.scene;
        let limits = &scene.config.train.action_space;
        let gripper = &scene.gripper;
        let world_from_palm = self
            .world
            .physics
            .bodies
            .get(self.world.gripper.palm)
            .map_or(Pose::IDENTITY, |b| *b.position());
        let world_from_tcp = world_from_palm * gripper.palm_from_tcp;
        let translation = clamp_norm(
            Vector::from_array(action.translation),
            limits.max_step_translation as f32,
        );
        let rotation = rotation_from_rotvec(clamp_norm(
            Vector::from_array(action.rotation),
            limits.max_step_rotation as f32,
        ));
        let target_tcp = Pose::from_parts(
            world_from_tcp.translation + translation,
            (rotation * world_from_tcp.rotation).normalize(),
        );
        let tcp_from_palm = gripper.palm_from_tcp.inverse();
        let substeps = scene.config.sim.substeps.max(1);
        (1..=substeps).map(move |k| {
            let alpha = k as f32 / substeps as f32;
            let tcp = Pose::from_parts(
                world_from_tcp
                    .translation
                    .lerp(target_tcp.translation, alpha),
                world_from_tcp.rotation.slerp(target_tcp.rotation, alpha),
            );
            tcp * tcp_from_palm
        })
    }

    /// [`FINAL_SETTLE_S`] of physics with the palm held where it is and the fingers as
    /// commanded: the world comes to rest before an end-of-episode judgement.
    fn settle(&mut self, context: &EnvContext) {
        let scene = &context.scene;
        let dt = scene.config.sim.physics_dt;
        let steps = (FINAL_SETTLE_S / dt.max(1e-6)).ceil() as u32;
        let palm = self.world.gripper.palm;
        for _ in 0..steps {
            if let Some(body) = self.world.physics.bodies.get_mut(palm) {
                let here = *body.position();
                body.set_next_kinematic_position(here);
            }
            scene.gripper.advance_fingers(
                &mut self.world.physics,
                &self.world.gripper,
                &mut self.episode.command,
                dt as f32,
            );
            self.world.physics.step();
        }
    }

    /// The part's pose as the policy perceives it: the trained mesh's tracked pose in the
    /// transfer evaluation, else the simulated part's own pose.
    pub fn perceived_part_pose(&self, context: &EnvContext) -> Pose {
        let pose = self.world.part_pose(&context.scene);
        match &context.perception {
            Some(p) => p.tracked(pose, self.episode.tracking_error),
            None => pose,
        }
    }

    fn outcome(&self, context: &EnvContext) -> StepOutcome {
        let scene = &context.scene;
        let world_from_object = self.world.object_pose(scene);
        let finite = pose_is_finite(&world_from_object)
            && self.body_poses_finite()
            && self.world.object_com(scene).is_finite();
        let mut outcome = StepOutcome {
            reward: 0.0,
            success: false,
            truncated: false,
            non_finite: !finite,
            left_workspace: false,
        };
        if !finite {
            return outcome;
        }
        let workspace = &scene.config.sim.workspace;
        let p = world_from_object.translation.to_array();
        outcome.left_workspace = (0..3)
            .any(|i| f64::from(p[i]) < workspace.min[i] || f64::from(p[i]) > workspace.max[i]);
        let progress = self.progress(context, world_from_object);
        outcome.reward = -progress.mean_flow;
        let contact_scale = scene.config.train.reward.contact_reward_scale as f32;
        if contact_scale > 0.0 {
            outcome.reward -= contact_scale * self.tcp_to_object_distance(context);
        }
        let limit = match context.judge {
            Judge::AnyStep => scene.config.train.episode_steps,
            Judge::AtEnd { horizon, .. } => horizon,
        };
        outcome.truncated = limit > 0 && self.episode.steps >= limit;
        let judged = match context.judge {
            Judge::AnyStep => true,
            Judge::AtEnd { .. } => outcome.truncated,
        };
        outcome.success =
            judged && !outcome.left_workspace && is_success(&scene.config.train.success, &progress);
        outcome
    }

    /// Whether the gripper's close command is still under way
    /// ([`crate::gripper::GripperModel::closing`]).
    pub fn gripper_closing(&self, context: &EnvContext) -> bool {
        context.scene.gripper.closing(
            &self.world.physics,
            &self.world.gripper,
            &self.episode.command,
        )
    }

    /// Whether the gripper squeezes something with its full force
    /// ([`crate::gripper::GripperModel::squeezes`]).
    pub fn gripper_squeezes(&self, context: &EnvContext) -> bool {
        context.scene.gripper.squeezes(
            &self.world.physics,
            &self.world.gripper,
            &self.episode.command,
        )
    }

    /// Distance from the gripper's tool centre point to the nearest object (or articulation)
    /// collider, metres: the contact reward of the NoContAct-Rew and TrajOpt-Rew baselines is
    /// minus this, scaled. Zero inside the object.
    pub fn tcp_to_object_distance(&self, context: &EnvContext) -> f32 {
        let bodies = &self.world.physics.bodies;
        let Some(palm) = bodies.get(self.world.gripper.palm) else {
            return 0.0;
        };
        let tcp = (*palm.position() * context.scene.gripper.palm_from_tcp).translation;
        self.world
            .obstacles
            .iter()
            .filter(|(_, role)| matches!(role, ColliderRole::Object | ColliderRole::Articulation))
            .filter_map(|(handle, _)| self.world.physics.colliders.get(*handle))
            .map(|c| c.shape().distance_to_point(c.position(), tcp, true))
            .fold(f32::INFINITY, f32::min)
            .min(10.0)
    }

    /// The goal-flow vector the residual policy acts on: the mean over the flow points of
    /// T_goal·q − T_obj·q (a translation, world frame), and the rotation from the object's
    /// orientation to the goal's as an axis-angle vector (world frame).
    pub fn goal_flow_vector(&self, context: &EnvContext) -> (Vector, Vector) {
        let world_from_object = self.perceived_part_pose(context);
        let goal = self.episode.world_from_perceived_goal;
        let q = match &context.perception {
            Some(p) => p.trained_centroid,
            None => context.flow.centroid,
        };
        let translation = goal.transform_point(q) - world_from_object.transform_point(q);
        let rotation = (goal.rotation * world_from_object.rotation.inverse()).normalize();
        (translation, rotation.to_scaled_axis())
    }

    fn body_poses_finite(&self) -> bool {
        self.world
            .physics
            .bodies
            .iter()
            .all(|(_, b)| pose_is_finite(b.position()) && b.linvel().is_finite())
    }

    pub fn progress(&self, context: &EnvContext, world_from_object: Pose) -> Progress {
        let scene = &context.scene;
        let joint = match (&scene.articulation, &self.world.articulation) {
            (Some(model), Some(handles)) => Some(model.joint_value(&self.world.physics, handles)),
            _ => None,
        };
        Progress {
            world_from_object,
            world_from_goal: self.episode.world_from_goal,
            mean_flow: context.flow.mean_flow(
                &self.world.part_pose(scene),
                &self.episode.world_from_part_goal,
            ),
            com_raised: self.world.object_com(scene).z - self.episode.initial_com_height,
            joint,
        }
    }

    pub fn state_values(&self, context: &EnvContext) -> StateValues {
        let scene = &context.scene;
        let bodies = &self.world.physics.bodies;
        let translation = |h| bodies.get(h).map_or(Vector::ZERO, |b| b.translation());
        let (joint, world_from_tracked_link) = match (&scene.articulation, &self.world.articulation)
        {
            (Some(model), Some(handles)) => (
                model.joint_value(&self.world.physics, handles),
                model.tracked_link_pose(&self.world.physics, handles),
            ),
            _ => (0.0, Pose::IDENTITY),
        };
        let world_from_object = match &context.perception {
            Some(p) => p.tracked(self.world.object_pose(scene), self.episode.tracking_error),
            None => self.world.object_pose(scene),
        };
        StateValues {
            world_from_object,
            left_finger: translation(self.world.gripper.fingers[0]),
            right_finger: translation(self.world.gripper.fingers[1]),
            gripper_rotation: bodies
                .get(self.world.gripper.palm)
                .map_or(Rotation::IDENTITY, |b| *b.rotation()),
            closed: self.episode.command.closed,
            world_from_goal: self.episode.world_from_perceived_object_goal,
            joint,
            world_from_tracked_link,
        }
    }

    pub fn state(&self, context: &EnvContext) -> State {
        context.layout.write(&self.state_values(context))
    }

    /// Puts the gripper's palm at `world_from_palm`, fingers open or closed, at rest, unless it
    /// would come within [`TELEPORT_MARGIN`] of the object or the background there.
    pub fn teleport_gripper(
        &mut self,
        context: &EnvContext,
        world_from_palm: Pose,
        open: bool,
    ) -> Result<(), EnvError> {
        if !pose_is_finite(&world_from_palm)
            || (world_from_palm.rotation.length() - 1.0).abs() > 1e-3
        {
            return Err(EnvError::InvalidPose);
        }
        let world_from_palm = Pose::from_parts(
            world_from_palm.translation,
            world_from_palm.rotation.normalize(),
        );
        let gripper = &context.scene.gripper;
        let q = if open {
            gripper.open_value()
        } else {
            gripper.closed_value()
        };
        if let Some(role) = self.first_obstacle_near(context, &world_from_palm, q) {
            return Err(EnvError::TeleportCollides {
                what: match role {
                    ColliderRole::Object | ColliderRole::Articulation => "object",
                    ColliderRole::Background => "background",
                    ColliderRole::Gripper => "gripper",
                },
            });
        }
        gripper.teleport(
            &mut self.world.physics,
            &self.world.gripper,
            world_from_palm,
            q,
        );
        self.episode.command = GripperCommand {
            closed: !open,
            finger_target: q,
        };
        Ok(())
    }

    /// The role of the first collider (object first, then the rest) within the margin of the
    /// gripper at `world_from_palm` with fingers at `q`.
    pub fn first_obstacle_near(
        &self,
        context: &EnvContext,
        world_from_palm: &Pose,
        q: f32,
    ) -> Option<ColliderRole> {
        self.world_obstacles()
            .first_near(context, world_from_palm, q)
    }

    /// The world's colliders a teleport keeps clear of, object colliders first, then the rest
    /// in their order: what [`Env::first_obstacle_near`] tests.
    pub fn world_obstacles(&self) -> Obstacles {
        let obstacles = &self.world.obstacles;
        let is_object = |role: &ColliderRole| *role == ColliderRole::Object;
        let objects = obstacles.iter().filter(|(_, role)| is_object(role));
        let others = obstacles.iter().filter(|(_, role)| !is_object(role));
        let mut items = Vec::new();
        for &(handle, role) in objects.chain(others) {
            let Some(collider) = self.world.physics.colliders.get(handle) else {
                continue;
            };
            // A body's pieces are one compound collider in the world (`world::one_collider`);
            // the teleport is tested against each piece, with its own bounding boxes.
            match collider.shape().as_compound() {
                Some(compound) => items.extend(compound.shapes().iter().map(|(pose, piece)| {
                    Obstacle::new(*collider.position() * *pose, piece.clone(), role)
                })),
                None => items.push(Obstacle::new(
                    *collider.position(),
                    collider.shared_shape().clone(),
                    role,
                )),
            }
        }
        Obstacles { items }
    }

    /// What the policy believes is there, at this instant, for the contact filter
    /// ([`Obstacles::blocked`]): the world's obstacles in its own world; in the transfer
    /// evaluation the trained parts where the policy perceives them (each trained link at the
    /// real link's pose, or the trained mesh at its tracked pose), then the background (the real
    /// object may still refuse the teleport).
    pub fn perceived_obstacles(&self, context: &EnvContext) -> Obstacles {
        let Some(perception) = &context.perception else {
            return self.world_obstacles();
        };
        let mut items = Vec::new();
        match (&perception.trained.articulation, &self.world.articulation) {
            // The trained parts at the real links' poses (the same joints and link frames).
            (Some(model), Some(handles)) => {
                for (link, &handle) in model.links.iter().zip(&handles.links) {
                    if let Some(body) = self.world.physics.bodies.get(handle) {
                        let world_from_link = *body.position();
                        items.extend(link.shapes.iter().map(|(link_from_shape, shape)| {
                            Obstacle::new(
                                world_from_link * *link_from_shape,
                                shape.clone(),
                                ColliderRole::Articulation,
                            )
                        }));
                    }
                }
            }
            _ => {
                let tracked = self.perceived_part_pose(context);
                items.extend(
                    perception
                        .trained
                        .object
                        .iter()
                        .flat_map(|o| o.pieces.iter())
                        .map(|(piece, _)| {
                            Obstacle::new(tracked, piece.clone(), ColliderRole::Object)
                        }),
                );
            }
        }
        items.extend(
            self.world
                .obstacles
                .iter()
                .filter(|(_, role)| *role == ColliderRole::Background)
                .filter_map(|(handle, _)| self.world.physics.colliders.get(*handle))
                .map(|c| {
                    Obstacle::new(
                        *c.position(),
                        c.shared_shape().clone(),
                        ColliderRole::Background,
                    )
                }),
        );
        Obstacles { items }
    }

    /// Puts the world where `observed` says: the object (or each link), the palm and the fingers,
    /// at rest, collider positions updated. Poses are taken as given (unit quaternions are the
    /// caller's to check). The episode's bookkeeping (gripper command, goals) is
    /// not touched; [`Env::restart_from_world`] recomputes the goals for a new episode.
    pub fn apply_observed(
        &mut self,
        context: &EnvContext,
        observed: &Observed,
    ) -> Result<(), EnvError> {
        let scene = &context.scene;
        let finite = observed
            .world_from_object
            .is_none_or(|p| pose_is_finite(&p))
            && observed.world_from_links.iter().all(pose_is_finite)
            && pose_is_finite(&observed.world_from_palm);
        if !finite {
            return Err(EnvError::InvalidPose);
        }
        let bodies = &mut self.world.physics.bodies;
        let mut place = |handle: RigidBodyHandle, pose: Pose| {
            if let Some(body) = bodies.get_mut(handle) {
                body.set_position(pose, true);
                if body.is_kinematic() {
                    body.set_next_kinematic_position(pose);
                }
                body.set_linvel(Vector::ZERO, true);
                body.set_angvel(Vector::ZERO, true);
            }
        };
        match (&self.world.articulation, self.world.object) {
            (Some(handles), _) => {
                if observed.world_from_links.len() != handles.links.len() {
                    return Err(EnvError::ObservedLinks {
                        got: observed.world_from_links.len(),
                        links: handles.links.len(),
                    });
                }
                for (&handle, &pose) in handles.links.iter().zip(&observed.world_from_links) {
                    place(handle, pose);
                }
            }
            (None, Some(object)) => {
                let pose = observed
                    .world_from_object
                    .ok_or(EnvError::ObservedObjectMissing)?;
                place(object, pose);
            }
            (None, None) => {}
        }
        let palm = observed.world_from_palm;
        place(self.world.gripper.palm, palm);
        let gripper = &scene.gripper;
        for finger in 0..2 {
            let kinematic = match observed.fingers {
                Fingers::Opening(q) => gripper.world_from_finger(&palm, finger, q),
                Fingers::Positions(p) => {
                    let mut pose = gripper.world_from_finger(&palm, finger, 0.0);
                    pose.translation = p[finger];
                    pose
                }
            };
            if !pose_is_finite(&kinematic) {
                return Err(EnvError::InvalidPose);
            }
            place(self.world.gripper.fingers[finger], kinematic);
        }
        let physics = &mut self.world.physics;
        physics
            .bodies
            .propagate_modified_body_positions_to_colliders(&mut physics.colliders);
        Ok(())
    }

    /// Starts a new episode from the world as it is (after [`Env::apply_observed`]): goals from
    /// the object's pose now, step count zero, fingers commanded open.
    pub fn restart_from_world(&mut self, context: &EnvContext) {
        let goals = Goals::of_start(context, &self.world);
        let open = context.scene.gripper.open_value();
        self.episode.steps = 0;
        self.episode.command = GripperCommand {
            closed: false,
            finger_target: open,
        };
        self.episode.world_from_goal = goals.world_from_goal;
        self.episode.world_from_part_goal = goals.world_from_part_goal;
        self.episode.world_from_perceived_goal = goals.world_from_perceived_goal;
        self.episode.world_from_perceived_object_goal = goals.world_from_perceived_object_goal;
        self.episode.initial_com_height = self.world.object_com(&context.scene).z;
    }

    pub fn snapshot(&self, context: &EnvContext) -> Snapshot {
        Snapshot {
            scene: scene_id(&context.scene),
            sets: PhysicsSets::of(&self.world.physics),
            episode: self.episode,
        }
    }

    /// Puts the env back exactly where `snapshot` was taken. The world's handles stay valid: a
    /// snapshot of the same scene has the same bodies under the same handles.
    pub fn restore(&mut self, context: &EnvContext, snapshot: &Snapshot) -> Result<(), EnvError> {
        if snapshot.scene != scene_id(&context.scene) {
            return Err(EnvError::ForeignSnapshot);
        }
        snapshot.sets.put_into(&mut self.world.physics);
        self.episode = snapshot.episode;
        Ok(())
    }
}
