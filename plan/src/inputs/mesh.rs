//! Triangle meshes from OBJ, STL, PLY and glTF/GLB files, decoded into one [`TriMesh`] and checked.

mod glb;
mod obj;
mod ply;
mod stl;

use std::fmt;
use std::path::Path;

use super::read::{ReadFailure, guard_panics, read_bounded};

/// Meshes with more triangles than this are refused: decimate them first.
pub const MAX_TRIANGLES: usize = 2_000_000;

/// An indexed triangle mesh in the file's own coordinates and units.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// The mesh file formats, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Wavefront `.obj`.
    Obj,
    /// `.stl`, ASCII or binary.
    Stl,
    /// `.ply`, ASCII or binary.
    Ply,
    /// Binary glTF `.glb`.
    Glb,
    /// JSON glTF `.gltf`, accepted only when its buffers are embedded (`data:` URIs).
    Gltf,
}

impl fmt::Display for MeshFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MeshFormat::Obj => "OBJ",
            MeshFormat::Stl => "STL",
            MeshFormat::Ply => "PLY",
            MeshFormat::Glb => "GLB",
            MeshFormat::Gltf => "glTF",
        })
    }
}

/// Why a mesh file could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("cannot read the mesh file: {reason}")]
    Io { reason: String },
    #[error(
        "mesh file is {bytes} bytes, larger than the limit of {limit} bytes; simplify the mesh"
    )]
    TooLarge { bytes: u64, limit: u64 },
    #[error(
        "unsupported mesh file extension `{extension}`: use .obj, .stl, .ply, .glb or a self-contained .gltf"
    )]
    UnsupportedExtension { extension: String },
    #[error(
        "the .gltf file refers to the external file `{uri}`; export a single .glb or embed the buffers"
    )]
    GltfExternalBuffer { uri: String },
    #[error("cannot decode the {format} mesh: {reason}")]
    Decode { format: MeshFormat, reason: String },
    #[error("the mesh has no triangles (only points, lines or nothing); export it with its faces")]
    NoTriangles,
    #[error("mesh vertex {index} has a NaN or infinite coordinate")]
    NonFiniteVertex { index: usize },
    #[error(
        "mesh triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices"
    )]
    IndexOutOfRange {
        triangle: usize,
        index: i64,
        vertices: usize,
    },
    #[error(
        "the mesh has {triangles} triangles, more than the limit of {limit}; decimate it first"
    )]
    TooManyTriangles { triangles: usize, limit: usize },
}

/// Size figures for a loaded mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshStats {
    pub vertices: usize,
    pub triangles: usize,
    /// Triangles with (numerically) zero area, including ones that repeat a vertex.
    pub degenerate_triangles: usize,
    /// Smallest coordinates over all vertices; zeros for a mesh without vertices.
    pub bbox_min: [f64; 3],
    /// Largest coordinates over all vertices; zeros for a mesh without vertices.
    pub bbox_max: [f64; 3],
}

/// The format named by the file extension (case-insensitive).
pub fn mesh_format(path: &Path) -> Result<MeshFormat, MeshError> {
    let extension = path
        .extension()
        .map(|extension| extension.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    match extension.as_str() {
        "obj" => Ok(MeshFormat::Obj),
        "stl" => Ok(MeshFormat::Stl),
        "ply" => Ok(MeshFormat::Ply),
        "glb" => Ok(MeshFormat::Glb),
        "gltf" => Ok(MeshFormat::Gltf),
        _ => Err(MeshError::UnsupportedExtension { extension }),
    }
}

/// Reads, decodes and checks a mesh file: at least one triangle, at most [`MAX_TRIANGLES`],
/// finite vertices, indices in range. All objects/meshes in the file are merged into one mesh.
pub fn load_mesh(path: &Path) -> Result<TriMesh, MeshError> {
    let format = mesh_format(path)?;
    let bytes = read_bounded(path).map_err(|failure| match failure {
        ReadFailure::Io { reason } => MeshError::Io { reason },
        ReadFailure::TooLarge { bytes, limit } => MeshError::TooLarge { bytes, limit },
    })?;
    let decoded = guard_panics(|| match format {
        MeshFormat::Obj => obj::decode(&bytes),
        MeshFormat::Stl => stl::decode(&bytes),
        MeshFormat::Ply => ply::decode(&bytes),
        MeshFormat::Glb | MeshFormat::Gltf => glb::decode(&bytes, format),
    })
    .map_err(|reason| MeshError::Decode { format, reason })??;
    check_mesh(decoded)
}

/// Size figures: counts, zero-area triangles and the bounding box.
pub fn mesh_stats(mesh: &TriMesh) -> MeshStats {
    let mut bbox_min = [f64::INFINITY; 3];
    let mut bbox_max = [f64::NEG_INFINITY; 3];
    for vertex in &mesh.vertices {
        for axis in 0..3 {
            bbox_min[axis] = bbox_min[axis].min(vertex[axis]);
            bbox_max[axis] = bbox_max[axis].max(vertex[axis]);
        }
    }
    if mesh.vertices.is_empty() {
        bbox_min = [0.0; 3];
        bbox_max = [0.0; 3];
    }
    let degenerate_triangles = mesh
        .triangles
        .iter()
        .filter(|triangle| is_degenerate(mesh, triangle))
        .count();
    MeshStats {
        vertices: mesh.vertices.len(),
        triangles: mesh.triangles.len(),
        degenerate_triangles,
        bbox_min,
        bbox_max,
    }
}

/// Zero area relative to the triangle's size; a triangle with an invalid index counts too.
fn is_degenerate(mesh: &TriMesh, triangle: &[u32; 3]) -> bool {
    let corner = |slot: usize| {
        mesh.vertices
            .get(triangle[slot] as usize)
            .map(|v| nalgebra::Vector3::new(v[0], v[1], v[2]))
    };
    let (Some(a), Some(b), Some(c)) = (corner(0), corner(1), corner(2)) else {
        return true;
    };
    let longest_edge_squared = (b - a)
        .norm_squared()
        .max((c - a).norm_squared())
        .max((c - b).norm_squared());
    (b - a).cross(&(c - a)).norm() <= 1e-12 * longest_edge_squared
}

/// Appends `triangle` unless the mesh is already at [`MAX_TRIANGLES`], so decoders stop early.
fn push_triangle(mesh: &mut TriMesh, triangle: [u32; 3]) -> Result<(), MeshError> {
    if mesh.triangles.len() >= MAX_TRIANGLES {
        return Err(MeshError::TooManyTriangles {
            triangles: mesh.triangles.len() + 1,
            limit: MAX_TRIANGLES,
        });
    }
    mesh.triangles.push(triangle);
    Ok(())
}

fn check_mesh(mesh: TriMesh) -> Result<TriMesh, MeshError> {
    if mesh.triangles.len() > MAX_TRIANGLES {
        return Err(MeshError::TooManyTriangles {
            triangles: mesh.triangles.len(),
            limit: MAX_TRIANGLES,
        });
    }
    if mesh.triangles.is_empty() {
        return Err(MeshError::NoTriangles);
    }
    for (triangle, corners) in mesh.triangles.iter().enumerate() {
        if let Some(&index) = corners
            .iter()
            .find(|&&index| index as usize >= mesh.vertices.len())
        {
            return Err(MeshError::IndexOutOfRange {
                triangle,
                index: i64::from(index),
                vertices: mesh.vertices.len(),
            });
        }
    }
    if let Some(index) = mesh
        .vertices
        .iter()
        .position(|vertex| !vertex.iter().all(|coordinate| coordinate.is_finite()))
    {
        return Err(MeshError::NonFiniteVertex { index });
    }
    Ok(mesh)
}

/// Converts a vertex count or offset to the `u32` index type.
fn vertex_index(index: usize, format: MeshFormat) -> Result<u32, MeshError> {
    u32::try_from(index).map_err(|_| MeshError::Decode {
        format,
        reason: format!("{index} vertices do not fit 32-bit indices"),
    })
}
