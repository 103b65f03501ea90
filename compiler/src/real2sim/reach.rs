//! Can the task be done at all? Once the object's pose is fitted, the goal and the randomised
//! start are placed in the world and checked against the scene: a goal whose centre lies outside
//! the workspace can never be reached (the runtime resets an object whose centre leaves it), so it
//! is an error; a goal pose that puts the object inside a background body, or a start square
//! that reaches past the table's edge, is most likely a mistake and gets a warning.
//!
//! Background bodies are tested by their exact shape (box, ramp, cylinder); mesh bodies are not
//! tested for penetration.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use zerobot_spec::goal::GoalSpec;
use zerobot_spec::{Diagnostic, Span, TaskFile};

use crate::inputs::mesh::TriMesh;
use crate::math::quaternion_from_wxyz;
use crate::plan::{Aabb, Plan, Pose, Shape, StaticBody};

/// Overlap with the scene beyond the start's own that is still contact, not a mistake.
const PENETRATION_TOLERANCE_M: f64 = 0.005;
/// At most this many of the object's vertices are tested.
const MAX_POINTS: usize = 2000;

/// Errors and warnings about where the goal and the start put the object.
#[derive(Debug, Default)]
pub struct ReachReport {
    pub errors: Vec<Diagnostic>,
    pub warnings: Vec<Diagnostic>,
}

/// Checks the method's variant: `object` is its fitted metric mesh in the object frame, at
/// `world_from_object` (the fit).
pub fn check_reach(
    plan: &Plan,
    task: &TaskFile,
    object: &TriMesh,
    world_from_object: &Pose,
) -> ReachReport {
    let mut report = ReachReport::default();
    let Some(variant) = plan.variants.first() else {
        return report;
    };
    let sim = &variant.sim;
    let workspace = &sim.workspace;
    let start = Placement::of(world_from_object);
    let relative = Placement::of(&variant.train.goal);
    let goal = Placement {
        translation: start.translation + relative.translation,
        rotation: relative.rotation * start.rotation,
    };
    let goal_span = goal_span(&task.goal);
    let workspace_span = task
        .scene
        .as_ref()
        .and_then(|s| s.workspace.as_ref())
        .map(|w| w.min.span);
    let outside =
        |p: &Vector3<f64>| (0..3).any(|i| p[i] < workspace.min[i] || p[i] > workspace.max[i]);

    if outside(&start.translation) {
        let mut diagnostic = Diagnostic::new(
            "compiler::start_outside_workspace",
            task.object.name.span,
            format!(
                "the object's fitted start {} lies outside the workspace {}",
                show(&start.translation),
                show_box(workspace)
            ),
        )
        .label("this object starts outside the workspace")
        .help("widen `scene.workspace` to hold the object, or check the camera pose of the view");
        if let Some(span) = workspace_span {
            diagnostic = diagnostic.related(span, "the workspace");
        }
        report.errors.push(diagnostic);
    }
    if outside(&goal.translation) {
        let mut diagnostic = Diagnostic::new(
            "compiler::goal_outside_workspace",
            goal_span,
            format!(
                "the goal puts the object's centre at {}, outside the workspace {}: no episode can reach it",
                show(&goal.translation),
                show_box(workspace)
            ),
        )
        .label("goal outside the workspace")
        .help("`goal.relative_pose.position` is added to the object's start (world axes, metres): give a goal inside `scene.workspace`, or widen the workspace");
        if let Some(span) = workspace_span {
            diagnostic = diagnostic.related(span, "the workspace");
        }
        report.errors.push(diagnostic);
    } else if let Some((body, sunk)) = sunk_below_start(object, &start, &goal, &sim.background) {
        report.warnings.push(
            Diagnostic::new(
                "compiler::goal_inside_background",
                goal_span,
                format!(
                    "the goal pose puts the object {:.0} mm deeper into the background body `{}` than it rests at its start",
                    sunk * 1000.0,
                    body.name
                ),
            )
            .label("goal overlaps the scene")
            .help("move the goal so the object rests on the scene, not in it (the goal position is relative to the start, in metres)")
            .warning(),
        );
    }

    // The randomised start: the corners of its square, with the rotation it was observed in.
    let extent = sim.reset.position_xy;
    if extent != [0.0, 0.0] {
        let span = task
            .randomize
            .as_ref()
            .and_then(|r| r.position_xy.as_ref())
            .map_or(Span::default(), |p| p.span);
        let corners: Vec<Vector3<f64>> = [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
            .iter()
            .map(|(sx, sy)| {
                start.translation + Vector3::new(sx * extent[0] / 2.0, sy * extent[1] / 2.0, 0.0)
            })
            .collect();
        if let Some(corner) = corners.iter().find(|c| outside(c)) {
            report.errors.push(
                Diagnostic::new(
                    "compiler::start_outside_workspace",
                    span,
                    format!(
                        "the randomised start reaches {}, outside the workspace {}",
                        show(corner),
                        show_box(workspace)
                    ),
                )
                .label("start square leaves the workspace")
                .help("make `randomize.position_xy` smaller (it is the full side of the square around the observed start), or widen `scene.workspace`"),
            );
        } else if let Some(corner) = corners
            .iter()
            .find(|c| !supported(c, workspace.min[2], &sim.background))
        {
            report.warnings.push(
                Diagnostic::new(
                    "compiler::start_unsupported",
                    span,
                    format!(
                        "the randomised start reaches ({:.3}, {:.3}), above no background body: an object started there falls",
                        corner[0], corner[1]
                    ),
                )
                .label("start square passes the table's edge")
                .help("make `randomize.position_xy` smaller so the whole square lies on the table")
                .warning(),
            );
        }
    }
    report
}

/// A rigid placement in f64.
struct Placement {
    translation: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
}

impl Placement {
    fn of(pose: &Pose) -> Self {
        Placement {
            translation: Vector3::from(pose.position),
            rotation: quaternion_from_wxyz(pose.quat_wxyz),
        }
    }

    fn apply(&self, p: &[f64; 3]) -> Point3<f64> {
        Point3::from(self.rotation * Vector3::from(*p) + self.translation)
    }

    fn inverse_apply(&self, p: &Point3<f64>) -> Vector3<f64> {
        self.rotation.inverse() * (p.coords - self.translation)
    }
}

/// Where the goal was written (its position, else its rotation).
fn goal_span(goal: &GoalSpec) -> Span {
    let pose = &goal.relative_pose;
    pose.position
        .as_ref()
        .map(|p| p.span)
        .or_else(|| pose.quat_wxyz.as_ref().map(|q| q.span))
        .or_else(|| pose.rpy_deg.as_ref().map(|r| r.span))
        .unwrap_or(goal.success.span)
}

/// The deepest any of the object's vertices at `placement` lies inside a background body, and
/// that body.
fn penetration<'a>(
    object: &TriMesh,
    placement: &Placement,
    background: &'a [StaticBody],
) -> Option<(&'a StaticBody, f64)> {
    let step = object.vertices.len().div_ceil(MAX_POINTS).max(1);
    let mut deepest: Option<(&StaticBody, f64)> = None;
    for vertex in object.vertices.iter().step_by(step) {
        let p = placement.apply(vertex);
        for body in background {
            if let Some(depth) = depth_inside(body, &p)
                && deepest.is_none_or(|(_, d)| depth > d)
            {
                deepest = Some((body, depth));
            }
        }
    }
    deepest
}

/// How far the object at `goal` sits deeper in the scene than at `start` (whose fit may overlap
/// the table by a few millimetres; the simulation settles it, and the goal moves with it): the
/// smallest lift that brings the goal's overlap down to the start's, with the body it overlaps.
/// `None` when the goal overlaps no more than the start (within the tolerance).
fn sunk_below_start<'a>(
    object: &TriMesh,
    start: &Placement,
    goal: &Placement,
    background: &'a [StaticBody],
) -> Option<(&'a StaticBody, f64)> {
    let allowed =
        penetration(object, start, background).map_or(0.0, |(_, d)| d) + PENETRATION_TOLERANCE_M;
    let overlap = |lift: f64| {
        let lifted = Placement {
            translation: goal.translation + Vector3::new(0.0, 0.0, lift),
            rotation: goal.rotation,
        };
        penetration(object, &lifted, background)
    };
    let (body, _) = overlap(0.0).filter(|(_, d)| *d > allowed)?;
    const STEP_M: f64 = 0.002;
    let lift = (1..=1000)
        .map(|i| f64::from(i) * STEP_M)
        .find(|&lift| overlap(lift).is_none_or(|(_, d)| d <= allowed))
        .unwrap_or(2.0);
    Some((body, lift))
}

/// Whether a vertical line down from `p` meets a background body above `floor`.
fn supported(p: &Vector3<f64>, floor: f64, background: &[StaticBody]) -> bool {
    let mut z = p[2];
    while z >= floor {
        let probe = Point3::new(p[0], p[1], z);
        if background
            .iter()
            .any(|body| depth_inside(body, &probe).is_some())
        {
            return true;
        }
        z -= 0.005;
    }
    false
}

/// How deep `p` (world) lies inside `body`: the distance to its nearest face, or `None` when
/// outside (or for a mesh body, which is not tested).
fn depth_inside(body: &StaticBody, p: &Point3<f64>) -> Option<f64> {
    let local = Placement::of(&body.world_from_body).inverse_apply(p);
    let depth = match &body.shape {
        Shape::Box { half_extents } => (0..3)
            .map(|i| half_extents[i] - local[i].abs())
            .fold(f64::INFINITY, f64::min),
        Shape::Cylinder {
            radius,
            half_height,
        } => {
            let r = (local[0] * local[0] + local[1] * local[1]).sqrt();
            (radius - r).min(half_height - local[2].abs())
        }
        Shape::Ramp {
            length,
            width,
            height,
        } => {
            // Height 0 at x = −length/2 rising to `height` at x = +length/2, frame at the
            // centre of the bounding box.
            let (hx, hy, hz) = (length / 2.0, width / 2.0, height / 2.0);
            let slope = Vector3::new(-height, 0.0, *length).normalize();
            let below_slope = -(local - Vector3::new(-hx, 0.0, -hz)).dot(&slope);
            [
                local[2] + hz,
                hy - local[1].abs(),
                hx - local[0],
                below_slope,
            ]
            .into_iter()
            .fold(f64::INFINITY, f64::min)
        }
        Shape::Mesh { .. } => return None,
    };
    (depth > 0.0).then_some(depth)
}

fn show(p: &Vector3<f64>) -> String {
    format!("[{:.3}, {:.3}, {:.3}]", p[0], p[1], p[2])
}

fn show_box(b: &Aabb) -> String {
    format!(
        "[{}, {}, {}]–[{}, {}, {}]",
        b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(shape: Shape, position: [f64; 3]) -> StaticBody {
        StaticBody {
            name: "b".into(),
            shape,
            world_from_body: Pose {
                position,
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            },
            friction: 0.5,
        }
    }

    #[test]
    fn depth_is_the_distance_to_the_nearest_face() {
        let table = body(
            Shape::Box {
                half_extents: [0.6, 0.5, 0.02],
            },
            [0.5, 0.0, -0.02],
        );
        let d = depth_inside(&table, &Point3::new(0.5, 0.0, -0.01)).unwrap();
        assert!((d - 0.01).abs() < 1e-12, "{d}");
        assert_eq!(depth_inside(&table, &Point3::new(0.5, 0.0, 0.01)), None);
        assert_eq!(depth_inside(&table, &Point3::new(1.2, 0.0, -0.02)), None);
    }

    #[test]
    fn a_ramp_holds_points_under_its_slope_only() {
        let ramp = body(
            Shape::Ramp {
                length: 0.4,
                width: 0.2,
                height: 0.1,
            },
            [0.0, 0.0, 0.05],
        );
        // Under the high end: inside; above the low end: outside.
        assert!(depth_inside(&ramp, &Point3::new(0.19, 0.0, 0.09)).is_some());
        assert_eq!(depth_inside(&ramp, &Point3::new(-0.19, 0.0, 0.02)), None);
        // Exactly halfway along, the surface is at half the height.
        assert!(depth_inside(&ramp, &Point3::new(0.0, 0.0, 0.049)).is_some());
        assert_eq!(depth_inside(&ramp, &Point3::new(0.0, 0.0, 0.051)), None);
    }

    #[test]
    fn a_cylinder_stands_along_z() {
        let post = body(
            Shape::Cylinder {
                radius: 0.05,
                half_height: 0.2,
            },
            [0.0, 0.0, 0.2],
        );
        assert!(depth_inside(&post, &Point3::new(0.0, 0.0, 0.39)).is_some());
        assert_eq!(depth_inside(&post, &Point3::new(0.06, 0.0, 0.2)), None);
        assert!(supported(
            &Vector3::new(0.0, 0.0, 0.5),
            -0.1,
            std::slice::from_ref(&post)
        ));
        assert!(!supported(&Vector3::new(0.2, 0.0, 0.5), -0.1, &[post]));
    }
}
