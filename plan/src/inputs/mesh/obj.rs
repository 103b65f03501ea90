//! Wavefront OBJ through `tobj`: polygons triangulated, all objects merged, materials ignored.

use std::io::Cursor;

use super::{MeshError, MeshFormat, TriMesh, push_triangle, vertex_index};

pub(super) fn decode(bytes: &[u8]) -> Result<TriMesh, MeshError> {
    #[allow(
        clippy::needless_update,
        reason = "tobj's optional features add fields to LoadOptions"
    )]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials do not matter for geometry; `mtllib` lines must not open other files.
    let (models, _materials) = tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|error| MeshError::Decode {
        format: MeshFormat::Obj,
        reason: error.to_string(),
    })?;

    let mut mesh = TriMesh::default();
    for model in &models {
        let base = vertex_index(mesh.vertices.len(), MeshFormat::Obj)?;
        mesh.vertices.extend(
            model
                .mesh
                .positions
                .chunks_exact(3)
                .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]),
        );
        for corners in model.mesh.indices.chunks_exact(3) {
            let triangle =
                [corners[0], corners[1], corners[2]].map(|index| index.saturating_add(base));
            push_triangle(&mut mesh, triangle)?;
        }
    }
    Ok(mesh)
}
