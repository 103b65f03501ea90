//! Goal flow (HACMan): for object surface points p, flow_p = T_goal·T_obj⁻¹·p − p (p in the
//! world); the reward is −mean‖flow_p‖. And the plan's success criteria.

use rapier3d::math::{Pose, Vector};
use zerobot_plan::SuccessConfig;

use crate::math::{SplitMix64, rotation_angle};
use crate::shapes::{AreaSampler, Mesh};

/// Points on the object's surface, in the object frame, sampled uniformly by area once per scene.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowPoints {
    pub points_in_object: Vec<Vector>,
    /// Their mean, object frame.
    pub centroid: Vector,
}

/// The flow points are sampled with this seed: the reward is a function of the scene only.
const FLOW_POINTS_SEED: u64 = 0x5A_F10E;

impl FlowPoints {
    /// `count` points uniform by area on `mesh`: a triangle by binary search on the cumulative
    /// areas, then a uniform point in it (square-root barycentric trick). Empty for an empty mesh.
    pub fn sample(mesh: &Mesh, count: usize) -> FlowPoints {
        let sampler = AreaSampler::new(mesh);
        let mut rng = SplitMix64::new(FLOW_POINTS_SEED);
        let points_in_object: Vec<Vector> = if sampler.is_empty() {
            Vec::new()
        } else {
            (0..count)
                .filter_map(|_| sampler.sample(mesh, &mut rng).map(|(p, _)| p))
                .collect()
        };
        let centroid =
            points_in_object.iter().copied().sum::<Vector>() / points_in_object.len().max(1) as f32;
        FlowPoints {
            points_in_object,
            centroid,
        }
    }

    /// mean‖flow_p‖: with p = T_obj·q for q in the object frame, T_goal·T_obj⁻¹·p − p is
    /// T_goal·q − T_obj·q. Zero without points.
    pub fn mean_flow(&self, world_from_object: &Pose, world_from_goal: &Pose) -> f32 {
        if self.points_in_object.is_empty() {
            return 0.0;
        }
        let sum: f32 = self
            .points_in_object
            .iter()
            .map(|&q| {
                (world_from_goal.transform_point(q) - world_from_object.transform_point(q)).length()
            })
            .sum();
        sum / self.points_in_object.len() as f32
    }
}

/// What the success criteria are evaluated on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub world_from_object: Pose,
    pub world_from_goal: Pose,
    pub mean_flow: f32,
    /// Height of the object's centre of mass above where it was at the episode's start.
    pub com_raised: f32,
    /// The tracked joint's value; `None` without an articulation.
    pub joint: Option<f32>,
}

/// Every criterion the plan gives must hold; a plan with none never succeeds.
pub fn is_success(criteria: &SuccessConfig, progress: &Progress) -> bool {
    let mut any = false;
    let mut all = true;
    let mut check = |holds: bool| {
        any = true;
        all &= holds;
    };
    if let Some(tolerance) = criteria.position_tolerance {
        let distance = (progress.world_from_object.translation
            - progress.world_from_goal.translation)
            .length();
        check(f64::from(distance) <= tolerance);
    }
    if let Some(tolerance) = criteria.rotation_tolerance {
        let error =
            progress.world_from_goal.rotation.inverse() * progress.world_from_object.rotation;
        check(f64::from(rotation_angle(error)) <= tolerance);
    }
    if let Some(below) = criteria.mean_flow_below {
        check(f64::from(progress.mean_flow) < below);
    }
    if let Some(raised) = criteria.com_raised_at_least {
        check(f64::from(progress.com_raised) >= raised);
    }
    if let Some(at_least) = criteria.joint_at_least {
        check(progress.joint.is_some_and(|j| f64::from(j) >= at_least));
    }
    any && all
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::math::Rotation;

    fn unit_square() -> Mesh {
        Mesh {
            vertices: vec![
                Vector::new(0.0, 0.0, 0.0),
                Vector::new(1.0, 0.0, 0.0),
                Vector::new(1.0, 1.0, 0.0),
                Vector::new(0.0, 1.0, 0.0),
                // A tiny far triangle that must get (almost) no points.
                Vector::new(10.0, 10.0, 0.0),
                Vector::new(10.001, 10.0, 0.0),
                Vector::new(10.0, 10.001, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]],
        }
    }

    #[test]
    fn sampling_is_uniform_by_area() {
        let points = FlowPoints::sample(&unit_square(), 4000);
        let on_square = points
            .points_in_object
            .iter()
            .filter(|p| p.x <= 1.0 && p.y <= 1.0)
            .count();
        assert!(on_square >= 3998, "{on_square}");
        let left_half = points.points_in_object.iter().filter(|p| p.x < 0.5).count();
        assert!(
            (left_half as f32 / 4000.0 - 0.5).abs() < 0.03,
            "{left_half}"
        );
    }

    #[test]
    fn flow_of_a_translation_is_its_length() {
        let points = FlowPoints::sample(&unit_square(), 100);
        let object = Pose::from_translation(Vector::new(0.3, 0.0, 0.0));
        let goal = Pose::from_translation(Vector::new(0.3, 0.2, 0.0));
        assert!((points.mean_flow(&object, &goal) - 0.2).abs() < 1e-5);
        assert_eq!(points.mean_flow(&goal, &goal), 0.0);
    }

    #[test]
    fn success_needs_every_given_criterion() {
        let goal = Pose::from_rotation(Rotation::from_rotation_z(0.5));
        let progress = Progress {
            world_from_object: Pose::from_translation(Vector::new(0.01, 0.0, 0.0)) * goal,
            world_from_goal: goal,
            mean_flow: 0.01,
            com_raised: 0.0,
            joint: None,
        };
        let mut criteria = SuccessConfig {
            position_tolerance: Some(0.02),
            rotation_tolerance: Some(0.1),
            mean_flow_below: None,
            com_raised_at_least: None,
            joint_at_least: None,
        };
        assert!(is_success(&criteria, &progress));
        criteria.com_raised_at_least = Some(0.05);
        assert!(!is_success(&criteria, &progress));
        let none = SuccessConfig {
            position_tolerance: None,
            rotation_tolerance: None,
            mean_flow_below: None,
            com_raised_at_least: None,
            joint_at_least: None,
        };
        assert!(!is_success(&none, &progress));
    }
}
