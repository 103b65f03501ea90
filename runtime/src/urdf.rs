//! URDF reading shared by the gripper and the articulation: link collision geometry as parry
//! shapes, joint origins and axes as rapier frames.

use std::path::{Path, PathBuf};

use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::prelude::SharedShape;

use crate::error::BuildError;
use crate::shapes::Mesh;

/// The URDF text of `builtin:franka_hand`, shipped with the crate.
pub const FRANKA_HAND_URDF: &str = include_str!("../assets/franka_hand.urdf");
pub const BUILTIN_FRANKA_HAND: &str = zerobot_plan::defaults::BUILTIN_GRIPPER;

/// A parsed URDF and the directory its mesh file names are relative to.
pub struct UrdfSource {
    pub robot: urdf_rs::Robot,
    pub dir: PathBuf,
    pub name: String,
}

/// Reads `spec`: `builtin:franka_hand` or a path relative to `base_dir`.
pub fn read_urdf(spec: &str, base_dir: &Path) -> Result<UrdfSource, BuildError> {
    if spec == BUILTIN_FRANKA_HAND {
        let robot = urdf_rs::read_from_string(FRANKA_HAND_URDF).map_err(|e| BuildError::Urdf {
            path: spec.to_string(),
            reason: e.to_string(),
        })?;
        return Ok(UrdfSource {
            robot,
            dir: base_dir.to_path_buf(),
            name: spec.to_string(),
        });
    }
    let path = base_dir.join(spec);
    // The compiler's reader: the same size limit and the same guard against a parser panic as
    // when the task was compiled (the file may have changed since).
    let robot = zerobot_plan::inputs::urdf::load_urdf(&path).map_err(|e| BuildError::Urdf {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    Ok(UrdfSource {
        robot,
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        name: path.display().to_string(),
    })
}

/// A URDF `<origin xyz rpy>`: fixed-axis roll, pitch, yaw (R = Rz·Ry·Rx).
pub fn pose_from_origin(origin: &urdf_rs::Pose) -> Pose {
    let [x, y, z] = origin.xyz.0;
    let [roll, pitch, yaw] = origin.rpy.0;
    let rotation = Rotation::from_rotation_z(yaw as f32)
        * Rotation::from_rotation_y(pitch as f32)
        * Rotation::from_rotation_x(roll as f32);
    Pose::from_parts(Vector::new(x as f32, y as f32, z as f32), rotation)
}

pub fn vector_from(v: &urdf_rs::Vec3) -> Vector {
    Vector::new(v.0[0] as f32, v.0[1] as f32, v.0[2] as f32)
}

/// How mesh geometry becomes collision shapes: a dynamic body needs convex pieces, a fixed one can
/// keep the exact triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshUse {
    ConvexComponents,
    TriMesh,
}

/// The collision shapes of a link in the link frame.
pub fn link_shapes(
    link: &urdf_rs::Link,
    dir: &Path,
    mesh_use: MeshUse,
) -> Result<Vec<(Pose, SharedShape)>, BuildError> {
    let mut shapes = Vec::new();
    for collision in &link.collision {
        let link_from_geometry = pose_from_origin(&collision.origin);
        // URDF cylinders and capsules stand along z, parry's along y.
        let z_up = Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
        match &collision.geometry {
            urdf_rs::Geometry::Box { size } => shapes.push((
                link_from_geometry,
                SharedShape::cuboid(
                    size.0[0] as f32 / 2.0,
                    size.0[1] as f32 / 2.0,
                    size.0[2] as f32 / 2.0,
                ),
            )),
            urdf_rs::Geometry::Sphere { radius } => {
                shapes.push((link_from_geometry, SharedShape::ball(*radius as f32)))
            }
            urdf_rs::Geometry::Cylinder { radius, length } => shapes.push((
                link_from_geometry * z_up,
                SharedShape::cylinder(*length as f32 / 2.0, *radius as f32),
            )),
            urdf_rs::Geometry::Capsule { radius, length } => shapes.push((
                link_from_geometry * z_up,
                SharedShape::capsule_y(*length as f32 / 2.0, *radius as f32),
            )),
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let path = dir.join(filename.trim_start_matches("file://"));
                let mut mesh = Mesh::load(&path, 1.0)?;
                if let Some(scale) = scale {
                    let s = vector_from(scale);
                    for v in &mut mesh.vertices {
                        *v *= s;
                    }
                }
                match mesh_use {
                    MeshUse::TriMesh => shapes.push((link_from_geometry, mesh.trimesh(&path)?)),
                    MeshUse::ConvexComponents => {
                        let hulls = mesh.component_hulls();
                        if hulls.is_empty() {
                            return Err(BuildError::DegenerateHull { path });
                        }
                        shapes.extend(hulls.into_iter().map(|h| (link_from_geometry, h)));
                    }
                }
            }
        }
    }
    Ok(shapes)
}

/// The frame of a joint in its child link (the joint's x axis along the URDF axis), so that a
/// rapier joint's free axis is its local x: rapier prismatic and revolute joints move along and
/// about x of their frames.
pub fn child_joint_frame(axis: Vector) -> Pose {
    let axis = axis.try_normalize().unwrap_or(Vector::X);
    Pose::from_rotation(Rotation::from_rotation_arc(Vector::X, axis))
}

/// The value of a one-dof joint between two bodies: the offset along the x axis of the joint
/// frames (prismatic) or the angle about it (revolute, in `(−π, π]`).
pub fn joint_value(
    world_from_body1: &Pose,
    body1_from_frame: &Pose,
    world_from_body2: &Pose,
    body2_from_frame: &Pose,
    revolute: bool,
) -> f32 {
    let frame1 = *world_from_body1 * *body1_from_frame;
    let frame2 = *world_from_body2 * *body2_from_frame;
    let frame1_from_frame2 = frame1.inv_mul(&frame2);
    if revolute {
        let q = frame1_from_frame2.rotation;
        let angle = 2.0 * q.x.atan2(q.w);
        if angle > std::f32::consts::PI {
            angle - 2.0 * std::f32::consts::PI
        } else if angle <= -std::f32::consts::PI {
            angle + 2.0 * std::f32::consts::PI
        } else {
            angle
        }
    } else {
        frame1_from_frame2.translation.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reason(result: Result<UrdfSource, BuildError>) -> String {
        match result {
            Err(BuildError::Urdf { reason, .. }) => reason,
            Err(other) => panic!("not a URDF error: {other}"),
            Ok(_) => panic!("accepted"),
        }
    }

    #[test]
    fn a_urdf_over_the_size_limit_is_refused_before_it_is_read() {
        let dir = tempfile::TempDir::new().unwrap();
        let file = std::fs::File::create(dir.path().join("huge.urdf")).unwrap();
        // Sparse: no disk is used, and nothing is read.
        file.set_len(zerobot_plan::inputs::MAX_INPUT_BYTES + 1)
            .unwrap();
        let reason = reason(read_urdf("huge.urdf", dir.path()));
        assert!(reason.contains("larger than the limit"), "{reason}");
    }

    #[test]
    fn a_broken_urdf_is_an_error_not_a_panic() {
        let dir = tempfile::TempDir::new().unwrap();
        for (name, text) in [
            ("empty.urdf", ""),
            ("binary.urdf", "\u{0}\u{1}<robot"),
            ("unclosed.urdf", "<robot name=\"r\"><link name=\"a\">"),
            (
                "bad_number.urdf",
                "<robot name=\"r\"><link name=\"a\"><inertial><mass value=\"x\"/></inertial></link></robot>",
            ),
        ] {
            std::fs::write(dir.path().join(name), text).unwrap();
            let reason = reason(read_urdf(name, dir.path()));
            assert!(!reason.is_empty(), "{name}");
        }
    }
}
