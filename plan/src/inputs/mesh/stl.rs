//! STL, ASCII through `stl_io` and binary read here.
//!
//! Many exporters start binary STL headers with "solid", which `stl_io` then parses as ASCII and
//! fails on; the exact binary size (84 + 50 bytes per triangle) tells the two apart reliably.

use std::collections::HashMap;
use std::io::Cursor;

use super::{MAX_TRIANGLES, MeshError, MeshFormat, TriMesh, push_triangle, vertex_index};

const HEADER_BYTES: usize = 84;
const TRIANGLE_RECORD_BYTES: usize = 50;

pub(super) fn decode(bytes: &[u8]) -> Result<TriMesh, MeshError> {
    let declared_triangles = bytes
        .get(80..HEADER_BYTES)
        .and_then(|count| <[u8; 4]>::try_from(count).ok())
        .map(|count| u32::from_le_bytes(count) as usize);
    let is_exact_binary_size = declared_triangles.is_some_and(|count| {
        count
            .checked_mul(TRIANGLE_RECORD_BYTES)
            .and_then(|payload| payload.checked_add(HEADER_BYTES))
            == Some(bytes.len())
    });
    if bytes.starts_with(b"solid") && !is_exact_binary_size {
        decode_ascii(bytes)
    } else {
        decode_binary(bytes, declared_triangles)
    }
}

fn decode_ascii(bytes: &[u8]) -> Result<TriMesh, MeshError> {
    let mut cursor = Cursor::new(bytes);
    let indexed = stl_io::create_stl_reader(&mut cursor)
        .and_then(|mut reader| reader.as_indexed_triangles())
        .map_err(|error| decode_error(format!("ASCII STL: {error}")))?;
    let mut mesh = TriMesh {
        vertices: indexed
            .vertices
            .iter()
            .map(|v| v.0.map(f64::from))
            .collect(),
        triangles: Vec::new(),
    };
    for face in &indexed.faces {
        let mut triangle = [0u32; 3];
        for (slot, &index) in face.vertices.iter().enumerate() {
            triangle[slot] = vertex_index(index, MeshFormat::Stl)?;
        }
        push_triangle(&mut mesh, triangle)?;
    }
    Ok(mesh)
}

fn decode_binary(bytes: &[u8], declared_triangles: Option<usize>) -> Result<TriMesh, MeshError> {
    let Some(count) = declared_triangles else {
        return Err(decode_error(format!(
            "not an ASCII STL (no \"solid\" line) and too short for a binary STL ({} bytes, the header alone is {HEADER_BYTES})",
            bytes.len()
        )));
    };
    let expected_bytes = HEADER_BYTES + count * TRIANGLE_RECORD_BYTES;
    if bytes.len() < expected_bytes {
        return Err(decode_error(format!(
            "binary STL is truncated: its header declares {count} triangles ({expected_bytes} bytes) but the file has {} bytes",
            bytes.len()
        )));
    }
    if count > MAX_TRIANGLES {
        return Err(MeshError::TooManyTriangles {
            triangles: count,
            limit: MAX_TRIANGLES,
        });
    }
    let mut welder = VertexWelder::default();
    let mut mesh = TriMesh::default();
    for record in bytes[HEADER_BYTES..expected_bytes].chunks_exact(TRIANGLE_RECORD_BYTES) {
        // Bytes 0..12 are the facet normal, recomputed downstream; 48..50 are attribute bytes.
        let mut triangle = [0u32; 3];
        for (slot, corner) in record[12..48].chunks_exact(12).enumerate() {
            let coordinate = |offset: usize| {
                f32::from_le_bytes([
                    corner[offset],
                    corner[offset + 1],
                    corner[offset + 2],
                    corner[offset + 3],
                ])
            };
            triangle[slot] = welder.index_of([coordinate(0), coordinate(4), coordinate(8)])?;
        }
        push_triangle(&mut mesh, triangle)?;
    }
    mesh.vertices = welder.vertices;
    Ok(mesh)
}

/// Merges bit-identical corners into shared vertices, as `stl_io` does for ASCII files.
#[derive(Default)]
struct VertexWelder {
    index_by_bits: HashMap<[u32; 3], u32>,
    vertices: Vec<[f64; 3]>,
}

impl VertexWelder {
    fn index_of(&mut self, corner: [f32; 3]) -> Result<u32, MeshError> {
        let bits = corner.map(f32::to_bits);
        if let Some(&index) = self.index_by_bits.get(&bits) {
            return Ok(index);
        }
        let index = vertex_index(self.vertices.len(), MeshFormat::Stl)?;
        self.index_by_bits.insert(bits, index);
        self.vertices.push(corner.map(f64::from));
        Ok(index)
    }
}

fn decode_error(reason: String) -> MeshError {
    MeshError::Decode {
        format: MeshFormat::Stl,
        reason,
    }
}
