//! Binary glTF (and self-contained JSON glTF) through `gltf`: every triangle-mode primitive of
//! the default scene, placed by its node transforms, merged into one mesh.

use nalgebra::{Matrix4, Vector4};

use super::{MeshError, MeshFormat, TriMesh, push_triangle, vertex_index};

/// Node trees deeper than this are refused: real assets are shallow, cycles are not.
const MAX_NODE_DEPTH: usize = 64;
/// Node visits allowed in total, so shared subtrees cannot blow up the traversal.
const MAX_NODE_VISITS: usize = 100_000;

pub(super) fn decode(bytes: &[u8], format: MeshFormat) -> Result<TriMesh, MeshError> {
    let decode_error = |reason: String| MeshError::Decode { format, reason };
    let ::gltf::Gltf { document, blob } =
        ::gltf::Gltf::from_slice(bytes).map_err(|error| decode_error(error.to_string()))?;
    for buffer in document.buffers() {
        if let ::gltf::buffer::Source::Uri(uri) = buffer.source()
            && !uri.starts_with("data:")
        {
            return Err(MeshError::GltfExternalBuffer {
                uri: uri.to_string(),
            });
        }
    }
    // Buffers only: textures are irrelevant to geometry and would be decoded without limits.
    let buffers = ::gltf::import_buffers(&document, None, blob)
        .map_err(|error| decode_error(error.to_string()))?;

    let mut collector = Collector {
        buffers: &buffers,
        format,
        mesh: TriMesh::default(),
        visits: 0,
    };
    match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => {
            for node in scene.nodes() {
                collector.visit(&node, &Matrix4::identity(), 0)?;
            }
        }
        // A file without scenes still has meshes; take them in their own frames.
        None => {
            for mesh in document.meshes() {
                collector.append_mesh(&mesh, &Matrix4::identity())?;
            }
        }
    }
    Ok(collector.mesh)
}

struct Collector<'a> {
    buffers: &'a [::gltf::buffer::Data],
    format: MeshFormat,
    mesh: TriMesh,
    visits: usize,
}

impl Collector<'_> {
    fn visit(
        &mut self,
        node: &::gltf::Node<'_>,
        world_from_parent: &Matrix4<f64>,
        depth: usize,
    ) -> Result<(), MeshError> {
        self.visits += 1;
        if depth >= MAX_NODE_DEPTH || self.visits > MAX_NODE_VISITS {
            return Err(MeshError::Decode {
                format: self.format,
                reason: format!(
                    "the node tree is deeper than {MAX_NODE_DEPTH} levels or has more than {MAX_NODE_VISITS} node instances"
                ),
            });
        }
        let parent_from_node = node.transform().matrix();
        let parent_from_node =
            Matrix4::from_fn(|row, column| f64::from(parent_from_node[column][row]));
        let world_from_node = world_from_parent * parent_from_node;
        if let Some(mesh) = node.mesh() {
            self.append_mesh(&mesh, &world_from_node)?;
        }
        for child in node.children() {
            self.visit(&child, &world_from_node, depth + 1)?;
        }
        Ok(())
    }

    fn append_mesh(
        &mut self,
        mesh: &::gltf::Mesh<'_>,
        world_from_mesh: &Matrix4<f64>,
    ) -> Result<(), MeshError> {
        for primitive in mesh.primitives() {
            if primitive.mode() != ::gltf::mesh::Mode::Triangles {
                continue;
            }
            let buffers = self.buffers;
            let reader = primitive.reader(|buffer| buffers.get(buffer.index()).map(|d| &d.0[..]));
            let Some(positions) = reader.read_positions() else {
                continue;
            };
            let base = self.mesh.vertices.len();
            for p in positions {
                let point_in_mesh =
                    Vector4::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]), 1.0);
                let point_in_world = world_from_mesh * point_in_mesh;
                self.mesh
                    .vertices
                    .push([point_in_world.x, point_in_world.y, point_in_world.z]);
            }
            let vertex_count = self.mesh.vertices.len() - base;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(indices) => indices.into_u32().collect(),
                None => (0..vertex_index(vertex_count, self.format)?).collect(),
            };
            for corners in indices.chunks_exact(3) {
                let mut triangle = [0u32; 3];
                for (slot, &index) in corners.iter().enumerate() {
                    if index as usize >= vertex_count {
                        return Err(MeshError::IndexOutOfRange {
                            triangle: self.mesh.triangles.len(),
                            index: i64::from(index),
                            vertices: vertex_count,
                        });
                    }
                    triangle[slot] = vertex_index(base + index as usize, self.format)?;
                }
                push_triangle(&mut self.mesh, triangle)?;
            }
        }
        Ok(())
    }
}
