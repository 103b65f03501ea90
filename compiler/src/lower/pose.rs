//! Poses: quaternion and roll-pitch-yaw checks.

use nalgebra::UnitQuaternion;
use zerobot_spec::pose::PoseSpec;
use zerobot_spec::{Diagnostic, Sp};

use super::Lowerer;
use crate::math::{
    QUATERNION_NORM_TOLERANCE, clean_zero, quaternion_from_wxyz, rotation_from_rpy_deg, wxyz,
};
use crate::plan::Pose;

/// The rotation of a pose; `None` after reporting a problem.
pub(crate) fn rotation(
    lowerer: &mut Lowerer,
    what: &str,
    pose: &PoseSpec,
) -> Option<UnitQuaternion<f64>> {
    match (&pose.quat_wxyz, &pose.rpy_deg) {
        (Some(quat), Some(rpy)) => {
            lowerer.report(
                Diagnostic::new(
                    "compiler::rotation_conflict",
                    rpy.span,
                    format!("{what} gives both `quat_wxyz` and `rpy_deg`"),
                )
                .label("second rotation")
                .related(quat.span, "first rotation")
                .help("keep one of the two: `quat_wxyz: [w, x, y, z]` or `rpy_deg: [roll, pitch, yaw]`"),
            );
            None
        }
        (Some(quat), None) => quaternion(lowerer, what, quat),
        (None, Some(rpy)) => Some(rotation_from_rpy_deg(rpy.value)),
        (None, None) => Some(UnitQuaternion::identity()),
    }
}

/// A unit quaternion written as `[w, x, y, z]`, refusing zero and non-unit ones.
pub(crate) fn quaternion(
    lowerer: &mut Lowerer,
    what: &str,
    quat: &Sp<[f64; 4]>,
) -> Option<UnitQuaternion<f64>> {
    let norm = quat.value.iter().map(|c| c * c).sum::<f64>().sqrt();
    if norm < 1e-9 {
        lowerer.report(
            Diagnostic::new(
                "compiler::quaternion_zero",
                quat.span,
                format!("{what}: the quaternion is zero and describes no rotation"),
            )
            .label("zero quaternion")
            .help("the identity rotation is `quat_wxyz: [1, 0, 0, 0]` (w first)"),
        );
        return None;
    }
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        let [w, x, y, z] = quat.value.map(|c| c / norm);
        lowerer.report(
            Diagnostic::new(
                "compiler::quaternion_norm",
                quat.span,
                format!("{what}: the quaternion has norm {norm:.4}, not 1"),
            )
            .label(format!("norm {norm:.4}"))
            .help(format!(
                "write a unit quaternion [w, x, y, z]; normalised this one is [{w:.4}, {x:.4}, {y:.4}, {z:.4}]"
            )),
        );
        return None;
    }
    Some(quaternion_from_wxyz(quat.value))
}

/// A pose for the plan; `None` after reporting a problem.
pub(crate) fn pose(lowerer: &mut Lowerer, what: &str, pose: &PoseSpec) -> Option<Pose> {
    let rotation = rotation(lowerer, what, pose)?;
    let position = pose.position.as_ref().map_or([0.0; 3], |p| p.value);
    Some(Pose {
        position: position.map(clean_zero),
        quat_wxyz: wxyz(&rotation),
    })
}

/// Checks that every entry of a size is positive.
pub(crate) fn positive_entries(lowerer: &mut Lowerer, what: &str, values: &Sp<[f64; 3]>) -> bool {
    let bad: Vec<String> = values
        .value
        .iter()
        .enumerate()
        .filter(|(_, v)| **v <= 0.0)
        .map(|(i, v)| format!("entry {i} is {v}"))
        .collect();
    if bad.is_empty() {
        return true;
    }
    lowerer.report(
        Diagnostic::new(
            "compiler::not_positive",
            values.span,
            format!(
                "{what} must be positive on every axis, but {}",
                bad.join(", ")
            ),
        )
        .label("zero or negative size")
        .help("sizes are full extents in metres, each greater than 0"),
    );
    false
}
