//! `articulation:` — the URDF, its tracked joint and link.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use zerobot_spec::Diagnostic;
use zerobot_spec::articulation::{ArticulationGeometry, ArticulationSpec};
use zerobot_spec::diagnostic::did_you_mean;

use super::Lowerer;
use super::pose::pose;
use crate::files::normalise;
use crate::inputs::urdf::{UrdfError, check_urdf_meshes, link_names, load_urdf, urdf_mesh_files};
use crate::plan::{ArticulationConfig, JointType, LinkGeometry, LinkRegion, Pose};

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
        let help = missing_link_help(&spec.tracked_link.value, &links);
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
    let geometry = match spec.geometry.as_ref().map(|g| g.value) {
        Some(ArticulationGeometry::Urdf) => LinkGeometry::Urdf,
        Some(ArticulationGeometry::Fitted) | None => LinkGeometry::Fitted,
    };
    let tracked_limits = (spec.joint.value.as_str(), limits);
    let segmentation = lower_segmentation(lowerer, spec, &robot, geometry, tracked_limits);
    Some(ArticulationConfig {
        urdf: file.written,
        joint: spec.joint.value.clone(),
        joint_type,
        tracked_link: spec.tracked_link.value.clone(),
        limits,
        world_from_base: world_from_base?,
        fixed_base: spec.fixed_base.as_ref().is_none_or(|f| f.value),
        root_link: root_link(&robot)
            .map(|l| l.name.clone())
            .unwrap_or_default(),
        geometry,
        segmentation,
    })
}

/// The help for a link name the URDF does not have: the closest name, else all of them.
fn missing_link_help(name: &str, links: &[String]) -> String {
    match did_you_mean(name, links.iter().map(String::as_str)) {
        Some(close) => format!("did you mean `{close}`?"),
        None => format!(
            "the URDF's links are {}",
            links
                .iter()
                .map(|l| format!("`{l}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The root link: the one no joint moves.
pub(crate) fn root_link(robot: &urdf_rs::Robot) -> Option<&urdf_rs::Link> {
    robot
        .links
        .iter()
        .find(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
}

/// `root_from_link` at rest (every joint at 0 clamped into its limits; the tracked joint's
/// limits are `tracked`'s), and the joint that moves the link: its origin and axis in the root
/// frame. `None` for the root or a link not reached from it.
fn rest_chain(
    robot: &urdf_rs::Robot,
    link: &str,
    tracked: (&str, [f64; 2]),
) -> Option<(Isometry3<f64>, [f64; 3], [f64; 3])> {
    let joint = robot.joints.iter().find(|j| j.child.link == link)?;
    let root_from_parent = match robot
        .joints
        .iter()
        .any(|j| j.child.link == joint.parent.link)
    {
        true => rest_chain(robot, &joint.parent.link, tracked)?.0,
        false => Isometry3::identity(),
    };
    let [x, y, z] = joint.origin.xyz.0;
    let [roll, pitch, yaw] = joint.origin.rpy.0;
    let parent_from_joint = Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    );
    let axis = Vector3::from(joint.axis.xyz.0);
    let axis = if axis.norm() > 1e-9 {
        axis.normalize()
    } else {
        Vector3::x()
    };
    let [lower, upper] = if joint.name == tracked.0 {
        tracked.1
    } else {
        [joint.limit.lower, joint.limit.upper]
    };
    let rest = if lower <= upper {
        0.0f64.clamp(lower, upper)
    } else {
        0.0
    };
    let motion = match joint.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), rest),
        ),
        urdf_rs::JointType::Prismatic => {
            Isometry3::from_parts(Translation3::from(axis * rest), UnitQuaternion::identity())
        }
        _ => Isometry3::identity(),
    };
    let root_from_joint = root_from_parent * parent_from_joint;
    let origin = root_from_joint.translation.vector;
    let axis_in_root = root_from_joint.rotation * axis;
    Some((
        root_from_joint * motion,
        [origin.x, origin.y, origin.z],
        [axis_in_root.x, axis_in_root.y, axis_in_root.z],
    ))
}

fn lower_segmentation(
    lowerer: &mut Lowerer,
    spec: &ArticulationSpec,
    robot: &urdf_rs::Robot,
    geometry: LinkGeometry,
    tracked: (&str, [f64; 2]),
) -> Vec<LinkRegion> {
    let root = root_link(robot).map(|l| l.name.clone()).unwrap_or_default();
    // A tracked link the URDF does not have is reported already.
    let tracked_exists = robot
        .links
        .iter()
        .any(|l| l.name == spec.tracked_link.value);
    let Some(regions) = &spec.segmentation else {
        if geometry == LinkGeometry::Fitted && spec.tracked_link.value != root && tracked_exists {
            lowerer.report(
                Diagnostic::new(
                    "compiler::segmentation_missing",
                    spec.tracked_link.span,
                    format!(
                        "the articulated object is built from the fitted mesh, but no `articulation.segmentation` says which part of it is `{}`",
                        spec.tracked_link.value
                    ),
                )
                .label("no region for this link")
                .help(format!(
                    "give `segmentation: [{{link: {}, box: {{center: [x, y, z], size: [x, y, z]}}}}]` (root-link frame), or `geometry: urdf` to simulate the URDF's meshes",
                    spec.tracked_link.value
                )),
            );
        }
        return Vec::new();
    };
    if geometry == LinkGeometry::Urdf {
        lowerer.report(
            Diagnostic::new(
                "compiler::segmentation_unused",
                regions.span,
                "`articulation.segmentation` is given, but `geometry: urdf` simulates the URDF's meshes",
            )
            .label("not used")
            .help("remove the segmentation, or remove `geometry: urdf` to cut the fitted mesh into links"),
        );
        return Vec::new();
    }
    super::check_unique_names(
        lowerer,
        "segmentation link",
        regions.value.iter().map(|r| &r.link),
    );
    let names = link_names(robot);
    let mut lowered = Vec::new();
    for region in &regions.value {
        let link = &region.link;
        if !names.contains(&link.value) {
            let help = missing_link_help(&link.value, &names);
            lowerer.report(
                Diagnostic::new(
                    "compiler::urdf_link_missing",
                    link.span,
                    format!("the URDF has no link `{}`", link.value),
                )
                .label("no such link")
                .help(help),
            );
            continue;
        }
        if link.value == root {
            lowerer.report(
                Diagnostic::new(
                    "compiler::segmentation_root",
                    link.span,
                    format!(
                        "`{}` is the root link: it gets what no region holds",
                        link.value
                    ),
                )
                .label("the root needs no region")
                .help("give regions for the links that joints move (e.g. the door)"),
            );
            continue;
        }
        let size_ok = super::pose::positive_entries(
            lowerer,
            &format!("the region of `{}` `box.size`", link.value),
            &region.region.value.size,
        );
        let Some((root_from_link, joint_origin, joint_axis)) =
            rest_chain(robot, &link.value, tracked)
        else {
            continue;
        };
        if size_ok {
            lowered.push(LinkRegion {
                link: link.value.clone(),
                center: region.region.value.center.value,
                half_extents: region.region.value.size.value.map(|s| s / 2.0),
                root_from_link: Pose {
                    position: root_from_link.translation.vector.into(),
                    quat_wxyz: crate::math::wxyz(&root_from_link.rotation),
                },
                joint_origin,
                joint_axis,
            });
        }
    }
    if !regions
        .value
        .iter()
        .any(|r| r.link.value == spec.tracked_link.value)
        && spec.tracked_link.value != root
        && tracked_exists
    {
        lowerer.report(
            Diagnostic::new(
                "compiler::segmentation_missing",
                regions.span,
                format!(
                    "no region is given for the tracked link `{}`",
                    spec.tracked_link.value
                ),
            )
            .label("the tracked link has no region")
            .help(format!(
                "add `{{link: {}, box: {{center: […], size: […]}}}}`",
                spec.tracked_link.value
            )),
        );
    }
    lowered
}
