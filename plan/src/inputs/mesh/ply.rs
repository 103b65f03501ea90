//! PLY (ASCII and binary) through `ply-rs-bw`: `vertex` x/y/z and `face` index lists, polygons
//! triangulated as fans.

use std::io::Cursor;

use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{Property, PropertyAccess, PropertyAccessResult};

use super::{MeshError, MeshFormat, TriMesh, push_triangle};

/// One PLY element, keeping only what a mesh needs (the crate's default element is a map per
/// element, far heavier for million-vertex scans).
#[derive(Debug, Default)]
struct PlyRecord {
    position: [Option<f64>; 3],
    indices: Vec<i64>,
}

impl PropertyAccess for PlyRecord {
    fn new() -> Self {
        Self::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let axis = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            "vertex_indices" | "vertex_index" => {
                return match index_list(property) {
                    Some(indices) => {
                        self.indices = indices;
                        PropertyAccessResult::Set
                    }
                    None => PropertyAccessResult::UnsupportedType,
                };
            }
            _ => return PropertyAccessResult::Ignored,
        };
        match scalar(&property) {
            Some(value) => {
                self.position[axis] = Some(value);
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::UnsupportedType,
        }
    }
}

fn scalar(property: &Property) -> Option<f64> {
    match *property {
        Property::Float(value) => Some(f64::from(value)),
        Property::Double(value) => Some(value),
        Property::Char(value) => Some(f64::from(value)),
        Property::UChar(value) => Some(f64::from(value)),
        Property::Short(value) => Some(f64::from(value)),
        Property::UShort(value) => Some(f64::from(value)),
        Property::Int(value) => Some(f64::from(value)),
        Property::UInt(value) => Some(f64::from(value)),
        _ => None,
    }
}

fn index_list(property: Property) -> Option<Vec<i64>> {
    fn widen<T: Into<i64>>(values: Vec<T>) -> Option<Vec<i64>> {
        Some(values.into_iter().map(Into::into).collect())
    }
    match property {
        Property::ListChar(values) => widen(values),
        Property::ListUChar(values) => widen(values),
        Property::ListShort(values) => widen(values),
        Property::ListUShort(values) => widen(values),
        Property::ListInt(values) => widen(values),
        Property::ListUInt(values) => widen(values),
        _ => None,
    }
}

pub(super) fn decode(bytes: &[u8]) -> Result<TriMesh, MeshError> {
    let ply = Parser::<PlyRecord>::new()
        .read_ply(&mut Cursor::new(bytes))
        .map_err(|error| decode_error(first_line(&error.to_string())))?;

    let Some(vertex_element) = ply.header.elements.get("vertex") else {
        return Err(decode_error("the file has no `vertex` element".to_string()));
    };
    for axis in ["x", "y", "z"] {
        if !vertex_element.properties.contains_key(axis) {
            return Err(decode_error(format!(
                "the `vertex` element has no `{axis}` property"
            )));
        }
    }
    let records = ply.payload.get("vertex").map(Vec::as_slice).unwrap_or(&[]);
    let mut mesh = TriMesh::default();
    for (index, record) in records.iter().enumerate() {
        let [Some(x), Some(y), Some(z)] = record.position else {
            return Err(decode_error(format!("vertex {index} lacks x, y or z")));
        };
        mesh.vertices.push([x, y, z]);
    }

    let faces = ply.payload.get("face").map(Vec::as_slice).unwrap_or(&[]);
    for face in faces {
        let Some((&first, rest)) = face.indices.split_first() else {
            continue;
        };
        for pair in rest.windows(2) {
            let triangle = [first, pair[0], pair[1]];
            let mut corners = [0u32; 3];
            for (slot, &index) in triangle.iter().enumerate() {
                corners[slot] = u32::try_from(index)
                    .ok()
                    .filter(|&corner| (corner as usize) < mesh.vertices.len())
                    .ok_or(MeshError::IndexOutOfRange {
                        triangle: mesh.triangles.len(),
                        index,
                        vertices: mesh.vertices.len(),
                    })?;
            }
            push_triangle(&mut mesh, corners)?;
        }
    }
    Ok(mesh)
}

/// The crate's messages can span lines and quote whole data lines; keep the first line.
fn first_line(message: &str) -> String {
    message
        .lines()
        .next()
        .unwrap_or_default()
        .trim()
        .to_string()
}

fn decode_error(reason: String) -> MeshError {
    MeshError::Decode {
        format: MeshFormat::Ply,
        reason,
    }
}
