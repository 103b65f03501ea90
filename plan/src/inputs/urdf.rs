//! URDF robot descriptions through `urdf-rs`, plus a check that the meshes they name exist.

use std::path::Path;

use super::read::{ReadFailure, guard_panics, read_bounded};

/// Why a URDF file, or a mesh it names, could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UrdfError {
    #[error("cannot read the URDF file: {reason}")]
    Io { reason: String },
    #[error("URDF file is {bytes} bytes, larger than the limit of {limit} bytes")]
    TooLarge { bytes: u64, limit: u64 },
    #[error("cannot parse the URDF: {reason}")]
    Decode { reason: String },
    #[error(
        "link `{link}` names mesh `{filename}`, which does not exist (paths are relative to the URDF file)"
    )]
    MissingMesh { link: String, filename: String },
    #[error(
        "link `{link}` names mesh `{filename}`: package:// and other URIs are not supported; use a path relative to the URDF file"
    )]
    UnsupportedMeshUri { link: String, filename: String },
}

/// Reads and parses a URDF file.
pub fn load_urdf(path: &Path) -> Result<urdf_rs::Robot, UrdfError> {
    let bytes = read_bounded(path).map_err(|failure| match failure {
        ReadFailure::Io { reason } => UrdfError::Io { reason },
        ReadFailure::TooLarge { bytes, limit } => UrdfError::TooLarge { bytes, limit },
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|error| UrdfError::Decode {
        reason: format!("the file is not UTF-8 text ({error})"),
    })?;
    guard_panics(|| urdf_rs::read_from_string(text))
        .map_err(|reason| UrdfError::Decode { reason })?
        .map_err(|error| UrdfError::Decode {
            reason: one_line(&error.to_string()),
        })
}

/// Joint names in file order.
pub fn joint_names(robot: &urdf_rs::Robot) -> Vec<String> {
    robot
        .joints
        .iter()
        .map(|joint| joint.name.clone())
        .collect()
}

/// Link names in file order.
pub fn link_names(robot: &urdf_rs::Robot) -> Vec<String> {
    robot.links.iter().map(|link| link.name.clone()).collect()
}

/// Every (link name, mesh filename) the URDF's visuals and collisions name, in link order.
fn mesh_references(robot: &urdf_rs::Robot) -> impl Iterator<Item = (&str, &String)> {
    robot.links.iter().flat_map(|link| {
        let geometries = link
            .visual
            .iter()
            .map(|visual| &visual.geometry)
            .chain(link.collision.iter().map(|collision| &collision.geometry));
        geometries.filter_map(move |geometry| match geometry {
            urdf_rs::Geometry::Mesh { filename, .. } => Some((link.name.as_str(), filename)),
            _ => None,
        })
    })
}

/// The mesh filenames the URDF's links name (visual and collision), in link order, once each.
pub fn urdf_mesh_files(robot: &urdf_rs::Robot) -> Vec<String> {
    let mut files: Vec<String> = Vec::new();
    for (_, filename) in mesh_references(robot) {
        if !files.contains(filename) {
            files.push(filename.clone());
        }
    }
    files
}

pub fn check_urdf_meshes(robot: &urdf_rs::Robot, urdf_path: &Path) -> Vec<UrdfError> {
    let urdf_dir = urdf_path.parent().unwrap_or_else(|| Path::new(""));
    let mut problems = Vec::new();
    for (link, filename) in mesh_references(robot) {
        let problem = if filename.contains("://") {
            Some(UrdfError::UnsupportedMeshUri {
                link: link.to_owned(),
                filename: filename.clone(),
            })
        } else if !urdf_dir.join(filename).is_file() {
            Some(UrdfError::MissingMesh {
                link: link.to_owned(),
                filename: filename.clone(),
            })
        } else {
            None
        };
        if let Some(problem) = problem
            && !problems.contains(&problem)
        {
            problems.push(problem);
        }
    }
    problems
}

/// urdf-rs wraps XML errors over several lines; a diagnostic wants one.
fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}
