//! `articulation:` — the URDF, its tracked joint and link.

use zerobot_spec::Diagnostic;
use zerobot_spec::articulation::ArticulationSpec;
use zerobot_spec::diagnostic::did_you_mean;

use super::Lowerer;
use super::pose::pose;
use crate::files::normalise;
use crate::inputs::urdf::{UrdfError, check_urdf_meshes, link_names, load_urdf, urdf_mesh_files};
use crate::plan::{ArticulationConfig, JointType};

pub(crate) fn lower_articulation(
    lowerer: &mut Lowerer,
    spec: &ArticulationSpec,
) -> Option<ArticulationConfig> {
    let world_from_base = pose(
        lowerer,
        "`articulation.world_from_base`",
        &spec.world_from_base,
    );
    let file = lowerer.file("articulation.urdf", &spec.urdf)?;
    let robot = match load_urdf(&file.disk) {
        Ok(robot) => robot,
        Err(error) => {
            lowerer.report(
                Diagnostic::new(
                    "compiler::urdf_decode",
                    spec.urdf.span,
                    format!("`articulation.urdf` (`{}`): {error}", file.written),
                )
                .label("this URDF")
                .help("the URDF must be valid XML with <robot>, <link> and <joint> elements"),
            );
            return None;
        }
    };
    for problem in check_urdf_meshes(&robot, &file.disk) {
        let code = match problem {
            UrdfError::UnsupportedMeshUri { .. } => "compiler::urdf_mesh_uri",
            _ => "compiler::urdf_missing_mesh",
        };
        lowerer.report(
            Diagnostic::new(
                code,
                spec.urdf.span,
                format!("`articulation.urdf` (`{}`): {problem}", file.written),
            )
            .label("in this URDF")
            .help("mesh filenames in the URDF are relative to the URDF file"),
        );
    }
    // The URDF's meshes are inputs too: hashed into the plan and kept inside the library root.
    let urdf_dir = std::path::Path::new(&file.written)
        .parent()
        .map(|p| p.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mesh_dir = file
        .disk
        .parent()
        .map(std::path::Path::to_path_buf)
        .unwrap_or_default();
    for filename in urdf_mesh_files(&robot) {
        if filename.contains("://") || !mesh_dir.join(&filename).is_file() {
            continue; // reported by check_urdf_meshes
        }
        let written = normalise(&format!("{urdf_dir}/{filename}"));
        let role = format!("articulation.urdf.mesh:{filename}");
        lowerer.file(&role, &zerobot_spec::Sp::new(written, spec.urdf.span));
    }
    let joint = robot.joints.iter().find(|j| j.name == spec.joint.value);
    let joint_type = match joint {
        None => {
            let names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
            let listed = names
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ");
            let help = match did_you_mean(&spec.joint.value, names.iter().copied()) {
                Some(close) => format!("did you mean `{close}`? The URDF's joints are {listed}"),
                None => format!("the URDF's joints are {listed}"),
            };
            lowerer.report(
                Diagnostic::new(
                    "compiler::urdf_joint_missing",
                    spec.joint.span,
                    format!(
                        "the URDF `{}` has no joint `{}`",
                        file.written, spec.joint.value
                    ),
                )
                .label("no such joint")
                .help(help),
            );
            None
        }
        Some(joint) => match joint.joint_type {
            urdf_rs::JointType::Revolute => Some(JointType::Revolute),
            urdf_rs::JointType::Prismatic => Some(JointType::Prismatic),
            ref other => {
                lowerer.report(
                    Diagnostic::new(
                        "compiler::urdf_joint_type",
                        spec.joint.span,
                        format!(
                            "joint `{}` is {}; only revolute and prismatic joints can be tracked",
                            spec.joint.value,
                            format!("{other:?}").to_lowercase()
                        ),
                    )
                    .label("not revolute or prismatic")
                    .help("name the door's or drawer's joint (revolute with limits, or prismatic)"),
                );
                None
            }
        },
    };
    let links = link_names(&robot);
    if !links.contains(&spec.tracked_link.value) {
        let help = match did_you_mean(&spec.tracked_link.value, links.iter().map(String::as_str)) {
            Some(close) => format!("did you mean `{close}`?"),
            None => format!(
                "the URDF's links are {}",
                links
                    .iter()
                    .map(|l| format!("`{l}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        lowerer.report(
            Diagnostic::new(
                "compiler::urdf_link_missing",
                spec.tracked_link.span,
                format!(
                    "the URDF `{}` has no link `{}`",
                    file.written, spec.tracked_link.value
                ),
            )
            .label("no such link")
            .help(help),
        );
    }
    let joint_type = joint_type?;
    let limits = match &spec.limits {
        Some(limits) => {
            let [lower, upper] = limits.value;
            if lower >= upper {
                lowerer.report(
                    Diagnostic::new(
                        "compiler::range_inverted",
                        limits.span,
                        format!("`articulation.limits` [{lower}, {upper}]: the lower limit is not below the upper"),
                    )
                    .label("lower ≥ upper")
                    .help("write `[lower, upper]` with lower < upper"),
                );
                return None;
            }
            match joint_type {
                JointType::Revolute => [lower.to_radians(), upper.to_radians()],
                JointType::Prismatic => [lower, upper],
            }
        }
        None => {
            let limit = &joint?.limit;
            if limit.lower >= limit.upper {
                lowerer.report(
                    Diagnostic::new(
                        "compiler::urdf_joint_limits",
                        spec.joint.span,
                        format!(
                            "joint `{}` has no usable limits in the URDF (lower {}, upper {})",
                            spec.joint.value, limit.lower, limit.upper
                        ),
                    )
                    .label("joint without limits")
                    .help(
                        "add `<limit lower=… upper=…>` to the joint, or give `articulation.limits`",
                    ),
                );
                return None;
            }
            [limit.lower, limit.upper]
        }
    };
    Some(ArticulationConfig {
        urdf: file.written,
        joint: spec.joint.value.clone(),
        joint_type,
        tracked_link: spec.tracked_link.value.clone(),
        limits,
        world_from_base: world_from_base?,
        fixed_base: spec.fixed_base.as_ref().is_none_or(|f| f.value),
    })
}
