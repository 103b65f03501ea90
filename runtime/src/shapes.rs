//! Collision shapes from the plan's geometry: meshes (OBJ, STL, PLY, glTF through the compiler's
//! loader), their convex hulls, connected components, and the background primitives.

use std::path::Path;

use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::prelude::SharedShape;
use zerobot_plan::Shape;
use zerobot_plan::inputs::mesh::load_mesh;

use crate::error::BuildError;
use crate::math::SplitMix64;

/// A triangle mesh in f32, ready for parry.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub vertices: Vec<Vector>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// The surface of collision shapes placed in one frame (a link's): convex polyhedra and
    /// triangle meshes as they are, primitives tessellated. Shapes of other kinds are skipped.
    pub fn of_shapes(shapes: &[(Pose, SharedShape)]) -> Mesh {
        let mut mesh = Mesh::default();
        for (frame_from_shape, shape) in shapes {
            let (vertices, triangles): (Vec<Vector>, Vec<[u32; 3]>) =
                if let Some(c) = shape.as_convex_polyhedron() {
                    c.to_trimesh()
                } else if let Some(t) = shape.as_trimesh() {
                    (t.vertices().to_vec(), t.indices().to_vec())
                } else if let Some(c) = shape.as_cuboid() {
                    c.to_trimesh()
                } else if let Some(b) = shape.as_ball() {
                    b.to_trimesh(16, 32)
                } else if let Some(c) = shape.as_cylinder() {
                    c.to_trimesh(32)
                } else if let Some(c) = shape.as_capsule() {
                    c.to_trimesh(16, 32)
                } else {
                    continue;
                };
            let offset = mesh.vertices.len() as u32;
            mesh.vertices.extend(
                vertices
                    .iter()
                    .map(|&v| frame_from_shape.transform_point(v)),
            );
            mesh.triangles
                .extend(triangles.iter().map(|t| t.map(|i| i + offset)));
        }
        mesh
    }
}

/// Points uniform by area on a mesh: a triangle by binary search on the cumulative areas, then
/// a uniform point in it (square-root barycentric trick). Used for the flow points and the
/// contact candidates.
#[derive(Debug, Clone, Default)]
pub struct AreaSampler {
    cumulative: Vec<f64>,
    total: f64,
}

impl AreaSampler {
    pub fn new(mesh: &Mesh) -> AreaSampler {
        let mut cumulative = Vec::with_capacity(mesh.triangles.len());
        let mut total = 0.0f64;
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
            total += f64::from((b - a).cross(c - a).length() * 0.5);
            cumulative.push(total);
        }
        AreaSampler { cumulative, total }
    }

    /// Whether the mesh has no area to sample on.
    pub fn is_empty(&self) -> bool {
        self.total <= 0.0
    }

    /// A point uniform by area on `mesh` (the mesh this sampler was built from) and the index of
    /// its triangle; `None` when there is no area.
    pub fn sample(&self, mesh: &Mesh, rng: &mut SplitMix64) -> Option<(Vector, usize)> {
        if self.is_empty() {
            return None;
        }
        let target = rng.next_f64() * self.total;
        let index = self
            .cumulative
            .partition_point(|&c| c <= target)
            .min(mesh.triangles.len() - 1);
        let [a, b, c] = mesh.triangles[index].map(|i| mesh.vertices[i as usize]);
        let r1 = rng.next_f64().sqrt() as f32;
        let r2 = rng.next_f64() as f32;
        Some((
            a * (1.0 - r1) + b * (r1 * (1.0 - r2)) + c * (r1 * r2),
            index,
        ))
    }
}

impl Mesh {
    /// Loads a mesh file and multiplies its coordinates by `scale`.
    pub fn load(path: &Path, scale: f64) -> Result<Mesh, BuildError> {
        let mesh = load_mesh(path).map_err(|e| BuildError::Mesh {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Ok(Mesh {
            vertices: mesh
                .vertices
                .iter()
                .map(|v| {
                    Vector::new(
                        (v[0] * scale) as f32,
                        (v[1] * scale) as f32,
                        (v[2] * scale) as f32,
                    )
                })
                .collect(),
            triangles: mesh.triangles,
        })
    }

    /// The mesh split into its connected components (triangles sharing a vertex index), each
    /// with only the vertices it uses. A door with a handle becomes slab + handle, so that their
    /// convex hulls leave the gap a finger grasps through.
    pub fn connected_components(&self) -> Vec<Mesh> {
        let mut parent: Vec<usize> = (0..self.vertices.len()).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for triangle in &self.triangles {
            let a = root(&mut parent, triangle[0] as usize);
            for &corner in &triangle[1..] {
                let b = root(&mut parent, corner as usize);
                if a != b {
                    parent[b] = a;
                }
            }
        }
        let mut component_of_root = vec![usize::MAX; self.vertices.len()];
        let mut components: Vec<Mesh> = Vec::new();
        let mut new_index = vec![u32::MAX; self.vertices.len()];
        for triangle in &self.triangles {
            let r = root(&mut parent, triangle[0] as usize);
            if component_of_root[r] == usize::MAX {
                component_of_root[r] = components.len();
                components.push(Mesh::default());
            }
            let component = &mut components[component_of_root[r]];
            let mut mapped = [0u32; 3];
            for (slot, &corner) in mapped.iter_mut().zip(triangle) {
                let corner = corner as usize;
                if new_index[corner] == u32::MAX {
                    new_index[corner] = component.vertices.len() as u32;
                    component.vertices.push(self.vertices[corner]);
                }
                *slot = new_index[corner];
            }
            component.triangles.push(mapped);
        }
        components
    }

    pub fn convex_hull(&self, path: &Path) -> Result<SharedShape, BuildError> {
        clean_convex_hull(&self.vertices).ok_or_else(|| BuildError::DegenerateHull {
            path: path.to_path_buf(),
        })
    }

    pub fn trimesh(&self, path: &Path) -> Result<SharedShape, BuildError> {
        SharedShape::trimesh(self.vertices.clone(), self.triangles.clone()).map_err(|e| {
            BuildError::TriMesh {
                path: path.to_path_buf(),
                reason: format!("{e:?}"),
            }
        })
    }

    /// One convex hull per connected component with a non-degenerate hull (flat components,
    /// e.g. a stray quad, carry no volume and are skipped).
    pub fn component_hulls(&self) -> Vec<SharedShape> {
        self.connected_components()
            .iter()
            .filter_map(|c| clean_convex_hull(&c.vertices))
            .collect()
    }
}

/// The convex hull of `points` without its redundant vertices: those in fewer than three of its
/// (merged, polygonal) faces, i.e. inside a face or in the middle of an edge. A turned mesh's
/// intermediate rings lie on the hull's sides: the slide_bowl bowl's hull drops from 140 to 96
/// vertices, the same solid, with cheaper support-point queries and no degenerate vertex normal
/// cones.
pub fn clean_convex_hull(points: &[Vector]) -> Option<SharedShape> {
    let hull = SharedShape::convex_hull(points)?;
    let polyhedron = hull.as_convex_polyhedron()?;
    let mut faces_of_vertex = vec![0usize; polyhedron.points().len()];
    let adjacent = polyhedron.vertices_adj_to_face();
    for face in polyhedron.faces() {
        let first = face.first_vertex_or_edge as usize;
        let count = face.num_vertices_or_edges as usize;
        for &v in adjacent.get(first..first + count).unwrap_or(&[]) {
            if let Some(n) = faces_of_vertex.get_mut(v as usize) {
                *n += 1;
            }
        }
    }
    let corners: Vec<Vector> = polyhedron
        .points()
        .iter()
        .zip(&faces_of_vertex)
        .filter(|&(_, &n)| n >= 3)
        .map(|(&p, _)| p)
        .collect();
    if corners.len() == polyhedron.points().len() || corners.len() < 4 {
        return Some(hull);
    }
    SharedShape::convex_hull(&corners).or(Some(hull))
}

/// A background body's shape, and the pose of that shape in the body frame (rapier's cylinder
/// stands along y, the plan's along z).
pub fn background_shape(shape: &Shape, base_dir: &Path) -> Result<(SharedShape, Pose), BuildError> {
    Ok(match shape {
        Shape::Box { half_extents } => (
            SharedShape::cuboid(
                half_extents[0] as f32,
                half_extents[1] as f32,
                half_extents[2] as f32,
            ),
            Pose::IDENTITY,
        ),
        Shape::Ramp {
            length,
            width,
            height,
        } => {
            let (hx, hy, hz) = (
                (*length / 2.0) as f32,
                (*width / 2.0) as f32,
                (*height / 2.0) as f32,
            );
            // Height 0 at x = −length/2, `height` at x = +length/2; frame at the bbox centre.
            let corners = [
                Vector::new(-hx, -hy, -hz),
                Vector::new(-hx, hy, -hz),
                Vector::new(hx, -hy, -hz),
                Vector::new(hx, hy, -hz),
                Vector::new(hx, -hy, hz),
                Vector::new(hx, hy, hz),
            ];
            let hull = SharedShape::convex_hull(&corners)
                .ok_or_else(|| BuildError::Invalid("the ramp has a zero extent".into()))?;
            (hull, Pose::IDENTITY)
        }
        Shape::Cylinder {
            radius,
            half_height,
        } => (
            SharedShape::cylinder(*half_height as f32, *radius as f32),
            Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        ),
        Shape::Mesh { path, scale } => {
            let path = base_dir.join(path);
            (Mesh::load(&path, *scale)?.trimesh(&path)?, Pose::IDENTITY)
        }
    })
}
