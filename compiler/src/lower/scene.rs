//! `scene:` and `robot:` — static bodies, the workspace, the gripper.

use zerobot_spec::Diagnostic;
use zerobot_spec::scene::{BackgroundSpec, RobotSpec, SceneSpec};

use super::object::mesh_file;
use super::pose::{pose, positive_entries};
use super::{Lowerer, check_name, check_unique_names};
use crate::defaults;
use crate::inputs::urdf::load_urdf;
use crate::plan::{Aabb, GripperConfig, Pose, Shape, StaticBody};

pub(crate) fn lower_background(
    lowerer: &mut Lowerer,
    scene: Option<&SceneSpec>,
) -> Vec<StaticBody> {
    let Some(bodies) = scene.and_then(|s| s.background.as_ref()) else {
        return vec![StaticBody {
            name: "table".to_owned(),
            shape: Shape::Box {
                half_extents: defaults::TABLE_SIZE.map(|s| s / 2.0),
            },
            world_from_body: Pose {
                position: defaults::TABLE_CENTRE,
                quat_wxyz: Pose::IDENTITY.quat_wxyz,
            },
            friction: defaults::FRICTION,
        }];
    };
    check_unique_names(
        lowerer,
        "background body",
        bodies.value.iter().map(|b| &b.name),
    );
    bodies
        .value
        .iter()
        .enumerate()
        .filter_map(|(index, body)| lower_body(lowerer, index, body))
        .collect()
}

fn lower_body(lowerer: &mut Lowerer, index: usize, body: &BackgroundSpec) -> Option<StaticBody> {
    check_name(lowerer, "the background body name", &body.name);
    let what = format!("`scene.background[{index}]` (`{}`)", body.name.value);
    let given: Vec<&str> = [
        body.box_shape.as_ref().map(|_| "box"),
        body.ramp.as_ref().map(|_| "ramp"),
        body.cylinder.as_ref().map(|_| "cylinder"),
        body.mesh.as_ref().map(|_| "mesh"),
    ]
    .into_iter()
    .flatten()
    .collect();
    if given.len() != 1 {
        let message = if given.is_empty() {
            format!("{what} has no shape")
        } else {
            format!("{what} has {} shapes ({})", given.len(), given.join(", "))
        };
        lowerer.report(
            Diagnostic::new("compiler::shape_count", body.name.span, message)
                .label("one shape per body")
                .help("give exactly one of `box`, `ramp`, `cylinder` or `mesh`; make several bodies for several shapes"),
        );
        return None;
    }
    let shape = if let Some(shape) = &body.box_shape {
        positive_entries(lowerer, &format!("{what} `box.size`"), &shape.size).then(|| Shape::Box {
            half_extents: shape.size.value.map(|s| s / 2.0),
        })
    } else if let Some(ramp) = &body.ramp {
        Some(Shape::Ramp {
            length: ramp.length.value,
            width: ramp.width.value,
            height: ramp.height.value,
        })
    } else if let Some(cylinder) = &body.cylinder {
        Some(Shape::Cylinder {
            radius: cylinder.radius.value,
            half_height: cylinder.height.value / 2.0,
        })
    } else if let Some(mesh) = &body.mesh {
        let role = format!("scene.background.{}.mesh", body.name.value);
        mesh_file(lowerer, &role, &mesh.path).map(|path| Shape::Mesh {
            path,
            scale: Lowerer::or(&mesh.scale, 1.0),
        })
    } else {
        None
    };
    let world_from_body = match &body.pose {
        Some(p) => pose(lowerer, &what, p),
        None => Some(Pose::IDENTITY),
    };
    Some(StaticBody {
        name: body.name.value.clone(),
        shape: shape?,
        world_from_body: world_from_body?,
        friction: Lowerer::or(&body.friction, defaults::FRICTION),
    })
}

pub(crate) fn lower_workspace(lowerer: &mut Lowerer, scene: Option<&SceneSpec>) -> Aabb {
    let Some(workspace) = scene.and_then(|s| s.workspace.as_ref()) else {
        return Aabb {
            min: defaults::WORKSPACE_MIN,
            max: defaults::WORKSPACE_MAX,
        };
    };
    let (min, max) = (workspace.min.value, workspace.max.value);
    if (0..3).any(|i| min[i] >= max[i]) {
        lowerer.report(
            Diagnostic::new(
                "compiler::range_inverted",
                workspace.max.span,
                format!("`scene.workspace.max` {max:?} is not above `min` {min:?} on every axis"),
            )
            .label("not above min")
            .related(workspace.min.span, "min")
            .help("give the lower corner as `min` and the upper corner as `max`"),
        );
    }
    Aabb { min, max }
}

pub(crate) fn lower_robot(
    lowerer: &mut Lowerer,
    robot: Option<&RobotSpec>,
) -> Option<GripperConfig> {
    let urdf = match robot.and_then(|r| r.urdf.as_ref()) {
        None => defaults::BUILTIN_GRIPPER.to_owned(),
        Some(path) => {
            let file = lowerer.file("robot.urdf", path)?;
            if let Err(error) = load_urdf(&file.disk) {
                lowerer.report(
                    Diagnostic::new("compiler::urdf_decode", path.span, format!("`robot.urdf` (`{}`): {error}", file.written))
                        .label("this URDF")
                        .help("the gripper URDF must be valid XML with a palm link and two prismatic finger joints"),
                );
                return None;
            }
            file.written
        }
    };
    let home = match robot.and_then(|r| r.home.as_ref()) {
        Some(home) => Some(pose(lowerer, "`robot.home`", home)?),
        None => None,
    };
    Some(GripperConfig {
        urdf,
        grip_force: robot.map_or(defaults::GRIP_FORCE, |r| {
            Lowerer::or(&r.grip_force, defaults::GRIP_FORCE)
        }),
        home,
    })
}
