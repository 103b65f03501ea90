//! The real-object stand-in: a policy trained on one mesh, deployed on another object, seen the
//! way the deployed system sees it.
//!
//! The real system (ZeroBot, Sec. III; the microwave experiment) knows only the mesh it trained
//! on. A pose tracker (FoundationPose in the paper) reports that mesh's pose on the real object;
//! the state vector, the goal flow and the contact sampler work on that mesh at that pose; the
//! physics is the real object's. [`Perception`] makes an [`EnvContext`](crate::env::EnvContext)
//! do exactly that: the physics comes from the "real" scene (the task's reference mesh at its
//! fitted pose), and everything the policy perceives comes from the trained mesh at its tracked
//! pose
//!
//! `world_from_trained(t) = world_from_real(t) · real_from_trained`,
//!
//! where `real_from_trained` comes from the two meshes' fits to the same view (both are in the
//! plan), optionally perturbed by a seeded tracker noise drawn at every control step.
//!
//! Contacts are sampled, filtered (against the trained mesh at its tracked pose and the
//! background) and scored on the trained mesh, then executed in the real world, which may refuse
//! them: the gripper would be teleported into the real object. The learner counts those.

use std::sync::Arc;

use rapier3d::math::{Pose, Rotation, Vector};

use crate::error::BuildError;
use crate::math::{SplitMix64, rotation_from_rotvec};
use crate::reward::FlowPoints;
use zerobot_plan::LinkGeometry;

use crate::world::{EnvConfig, Scene};

/// The tracker's error: each control step, a translation with independent N(0, σ²) components
/// (`position_m`, metres) and a rotation about a uniformly random axis by an N(0, σ²) angle
/// (`rotation_rad`), applied in the world frame about the tracked mesh's origin.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackingNoise {
    pub position_m: f32,
    pub rotation_rad: f32,
}

impl TrackingNoise {
    pub fn is_zero(&self) -> bool {
        self.position_m == 0.0 && self.rotation_rad == 0.0
    }

    /// One draw of the error as a world-frame correction `Δ` (tracked = `Δ ∘ true`, with Δ's
    /// rotation about the tracked origin, see [`Perception::tracked`]).
    pub fn draw(&self, rng: &mut SplitMix64) -> (Vector, Rotation) {
        if self.is_zero() {
            return (Vector::ZERO, Rotation::IDENTITY);
        }
        let offset = Vector::new(
            rng.normal() as f32,
            rng.normal() as f32,
            rng.normal() as f32,
        ) * self.position_m;
        let axis = Vector::new(
            rng.normal() as f32,
            rng.normal() as f32,
            rng.normal() as f32,
        )
        .try_normalize()
        .unwrap_or(Vector::Z);
        let angle = rng.normal() as f32 * self.rotation_rad;
        (offset, rotation_from_rotvec(axis * angle))
    }
}

/// The per-episode tracker stream is this stream of the episode's seed: the episode's own
/// randomness (its reset and the next episode's seed) is untouched by the tracker.
pub const TRACKER_STREAM: u64 = 0x7_2AC4;

/// What the deployed system perceives the real object through.
#[derive(Debug, Clone)]
pub struct Perception {
    /// The trained mesh's scene: its surface and convex pieces (object frame) are what the
    /// contact sampler samples on and filters against.
    pub trained: Arc<Scene>,
    /// The trained mesh's frame in the real object's frame.
    pub real_from_trained: Pose,
    /// The trained mesh's flow centroid (its frame), for the residual's goal-flow vector.
    pub trained_centroid: Vector,
    pub noise: TrackingNoise,
}

impl Perception {
    /// The perception of `trained` for a real world built from `real`: both are variants of one
    /// plan whose object was fitted to the same view. Refused for variants without assets, and
    /// for articulated scenes that simulate the URDF's own meshes (physics and perception would
    /// be the same geometry).
    ///
    /// An articulated object built from fitted parts (`geometry: fitted`) has the same joints
    /// and link frames in both worlds (the articulation is given): the tracker reports each
    /// link's frame, and the trained parts are perceived at the real links' poses
    /// (`real_from_trained` is the identity then).
    pub fn new(
        real: &EnvConfig,
        trained: &EnvConfig,
        noise: TrackingNoise,
    ) -> Result<Perception, BuildError> {
        let urdf_geometry = |c: &EnvConfig| {
            c.sim
                .articulation
                .as_ref()
                .is_some_and(|a| a.geometry == LinkGeometry::Urdf)
        };
        if urdf_geometry(real) || urdf_geometry(trained) {
            return Err(BuildError::Invalid(
                "the transfer evaluation needs the object's own geometry: this articulated scene \
                 simulates the URDF's meshes (`articulation.geometry: urdf`), so its physics and its \
                 perception are the same"
                    .into(),
            ));
        }
        if real.sim.articulation.is_some() != trained.sim.articulation.is_some() {
            return Err(BuildError::Invalid(
                "the real and the trained scene must both be articulated, or both rigid".into(),
            ));
        }
        let (Some(real_assets), Some(trained_assets)) =
            (&real.sim.object.assets, &trained.sim.object.assets)
        else {
            return Err(BuildError::MissingObjectAssets);
        };
        let scene = Scene::build(trained)?;
        let real_from_trained = if trained.sim.articulation.is_some() {
            Pose::IDENTITY
        } else {
            let world_from_real = crate::math::pose_from_plan(&real_assets.world_from_object);
            let world_from_trained = crate::math::pose_from_plan(&trained_assets.world_from_object);
            world_from_real.inverse() * world_from_trained
        };
        let flow = FlowPoints::sample(
            scene.part_surface(),
            trained.train.reward.flow_points as usize,
        );
        Ok(Perception {
            trained: scene,
            real_from_trained,
            trained_centroid: flow.centroid,
            noise,
        })
    }

    /// The trained mesh's tracked pose given the real object's pose and the tracker's current
    /// error `(offset, rotation)`.
    pub fn tracked(&self, world_from_real: Pose, error: (Vector, Rotation)) -> Pose {
        let exact = world_from_real * self.real_from_trained;
        Pose::from_parts(
            exact.translation + error.0,
            (error.1 * exact.rotation).normalize(),
        )
    }
}

/// When an episode's success is judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Judge {
    /// At every step: the episode ends at the first step that meets the criteria (training, and
    /// the stopping rule's greedy evaluation).
    #[default]
    AnyStep,
    /// Where the paper judges it: when the episode ends, after the policy's last action (step
    /// `horizon`) and, with `settle`, [`FINAL_SETTLE_S`] with the gripper held still. Passing
    /// through the goal does not end the episode.
    AtEnd { horizon: u32, settle: bool },
}

impl Judge {
    /// The evaluations' rule: at the end, after the settle.
    pub fn at_end(horizon: u32) -> Judge {
        Judge::AtEnd {
            horizon,
            settle: true,
        }
    }
}

/// Seconds the world is left to settle after the last action before an `AtEnd` judgement.
pub const FINAL_SETTLE_S: f64 = 0.5;
