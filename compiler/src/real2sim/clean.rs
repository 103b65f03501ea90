//! Mesh repair before sampling and decomposition: weld duplicate vertices, drop degenerate
//! triangles and unused vertices, and report how closed the surface is.

use std::collections::HashMap;

use crate::inputs::mesh::TriMesh;

/// Vertices closer than this fraction of the bounding-box diagonal are one vertex: exporters
/// often write each triangle with its own copies of the corners.
const WELD_FRACTION: f64 = 1e-9;

/// What cleaning changed and what the cleaned surface looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MeshReport {
    /// Input vertices merged into an earlier vertex at the same place.
    pub welded_vertices: usize,
    /// Triangles dropped because two corners are the same vertex or the area is zero.
    pub degenerate_triangles: usize,
    /// Vertices no kept triangle uses, dropped.
    pub unreferenced_vertices: usize,
    /// Edges used by exactly one triangle: holes in the surface.
    pub boundary_edges: usize,
    /// Connected chains of boundary edges (one per hole).
    pub boundary_loops: usize,
    /// Edges shared by three or more triangles.
    pub non_manifold_edges: usize,
    /// No boundary edges, no non-manifold edges, at least one triangle.
    pub watertight: bool,
}

/// The cleaned mesh (vertices in first-use order of the input) and its report.
pub fn clean_mesh(mesh: &TriMesh) -> (TriMesh, MeshReport) {
    let mut report = MeshReport::default();
    let tolerance = WELD_FRACTION * bounding_diagonal(&mesh.vertices);
    let (representative, welded) = weld(&mesh.vertices, tolerance);
    report.welded_vertices = welded;

    let mut kept = Vec::with_capacity(mesh.triangles.len());
    for triangle in &mesh.triangles {
        let Some(corners) = triangle
            .iter()
            .map(|&i| representative.get(i as usize).copied())
            .collect::<Option<Vec<u32>>>()
        else {
            // An index out of range names no point: nothing to keep.
            report.degenerate_triangles += 1;
            continue;
        };
        let [a, b, c] = [corners[0], corners[1], corners[2]];
        let repeated = a == b || b == c || a == c;
        if repeated || !has_area(&mesh.vertices, [a, b, c], tolerance) {
            report.degenerate_triangles += 1;
            continue;
        }
        kept.push([a, b, c]);
    }

    // Renumber the used representatives densely, in the order triangles first use them.
    let mut new_index = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    for triangle in &mut kept {
        for corner in triangle.iter_mut() {
            let slot = &mut new_index[*corner as usize];
            if *slot == u32::MAX {
                *slot = vertices.len() as u32;
                vertices.push(mesh.vertices[*corner as usize]);
            }
            *corner = *slot;
        }
    }
    report.unreferenced_vertices = mesh.vertices.len() - welded - vertices.len();

    let cleaned = TriMesh {
        vertices,
        triangles: kept,
    };
    let topology = edge_topology(&cleaned);
    report.boundary_edges = topology.boundary_edges;
    report.boundary_loops = topology.boundary_loops;
    report.non_manifold_edges = topology.non_manifold_edges;
    report.watertight = !cleaned.triangles.is_empty()
        && topology.boundary_edges == 0
        && topology.non_manifold_edges == 0;
    (cleaned, report)
}

fn bounding_diagonal(vertices: &[[f64; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let d2: f64 = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum();
    if d2.is_finite() { d2.sqrt() } else { 0.0 }
}

/// For each vertex the index of the first vertex within `tolerance` of it, and how many were
/// merged. Vertices are hashed into cells of side `tolerance`; a match may sit in a
/// neighbouring cell, so all 27 are searched.
fn weld(vertices: &[[f64; 3]], tolerance: f64) -> (Vec<u32>, usize) {
    let cell_size = if tolerance > 0.0 {
        tolerance
    } else {
        f64::MIN_POSITIVE
    };
    let cell_of = |v: &[f64; 3]| v.map(|x| (x / cell_size).floor() as i64);
    let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut representative = Vec::with_capacity(vertices.len());
    let mut welded = 0;
    for (index, vertex) in vertices.iter().enumerate() {
        let cell = cell_of(vertex);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let neighbour = [cell[0] + dx, cell[1] + dy, cell[2] + dz];
                    for &candidate in cells.get(&neighbour).into_iter().flatten() {
                        let other = vertices[candidate as usize];
                        let d2: f64 = (0..3).map(|k| (other[k] - vertex[k]).powi(2)).sum();
                        if d2 <= tolerance * tolerance {
                            found = Some(candidate);
                            break 'search;
                        }
                    }
                }
            }
        }
        match found {
            Some(candidate) => {
                welded += 1;
                representative.push(candidate);
            }
            None => {
                cells.entry(cell).or_default().push(index as u32);
                representative.push(index as u32);
            }
        }
    }
    (representative, welded)
}

/// Zero area up to the weld tolerance: a sliver thinner than the tolerance is a line.
fn has_area(vertices: &[[f64; 3]], [a, b, c]: [u32; 3], tolerance: f64) -> bool {
    let (a, b, c) = (
        vertices[a as usize],
        vertices[b as usize],
        vertices[c as usize],
    );
    let cross = super::surface::doubled_area_normal(a, b, c);
    let doubled_area = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    doubled_area > tolerance * tolerance
}

struct EdgeTopology {
    boundary_edges: usize,
    boundary_loops: usize,
    non_manifold_edges: usize,
}

fn edge_topology(mesh: &TriMesh) -> EdgeTopology {
    let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut boundary: Vec<(u32, u32)> = uses
        .iter()
        .filter(|&(_, &count)| count == 1)
        .map(|(&edge, _)| edge)
        .collect();
    boundary.sort_unstable();
    let non_manifold_edges = uses.values().filter(|&&count| count > 2).count();

    // Loops are the connected components of the boundary edges.
    let mut parent: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            parent[v as usize] = parent[parent[v as usize] as usize];
            v = parent[v as usize];
        }
        v
    }
    let mut components = 0usize;
    let mut touched = vec![false; mesh.vertices.len()];
    for &(a, b) in &boundary {
        for v in [a, b] {
            if !touched[v as usize] {
                touched[v as usize] = true;
                components += 1;
            }
        }
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra != rb {
            parent[ra as usize] = rb;
            components -= 1;
        }
    }
    EdgeTopology {
        boundary_edges: boundary.len(),
        boundary_loops: components,
        non_manifold_edges,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube with outward winding, each triangle with its own three vertices.
    fn triangle_soup_cube() -> TriMesh {
        let corners = |i: u32| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64];
        let quads: [[u32; 4]; 6] = [
            [0, 2, 3, 1], // z = 0
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let mut mesh = TriMesh::default();
        for [a, b, c, d] in quads {
            for tri in [[a, b, c], [a, c, d]] {
                let base = mesh.vertices.len() as u32;
                mesh.vertices.extend(tri.map(corners));
                mesh.triangles.push([base, base + 1, base + 2]);
            }
        }
        mesh
    }

    #[test]
    fn triangle_soup_cube_welds_to_a_closed_cube() {
        let soup = triangle_soup_cube();
        assert_eq!(soup.vertices.len(), 36);
        let (cube, report) = clean_mesh(&soup);
        assert_eq!(cube.vertices.len(), 8);
        assert_eq!(cube.triangles.len(), 12);
        assert_eq!(report.welded_vertices, 28);
        assert_eq!(report.degenerate_triangles, 0);
        assert_eq!(report.boundary_edges, 0);
        assert_eq!(report.boundary_loops, 0);
        assert!(report.watertight);
    }

    #[test]
    fn a_missing_face_is_one_hole_of_four_edges() {
        let mut soup = triangle_soup_cube();
        soup.triangles.truncate(10);
        let (_, report) = clean_mesh(&soup);
        assert_eq!(report.boundary_edges, 4);
        assert_eq!(report.boundary_loops, 1);
        assert_eq!(report.non_manifold_edges, 0);
        assert_eq!(report.unreferenced_vertices, 0);
        assert!(!report.watertight);
    }

    #[test]
    fn three_triangles_on_one_edge_are_non_manifold() {
        let mesh = TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.5, 1.0, 0.0],
                [0.5, -1.0, 0.0],
                [0.5, 0.0, 1.0],
            ],
            triangles: vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]],
        };
        let (_, report) = clean_mesh(&mesh);
        assert_eq!(report.non_manifold_edges, 1);
        assert!(!report.watertight);
    }

    #[test]
    fn degenerate_triangles_and_unused_vertices_are_dropped() {
        let mesh = TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [2.0, 0.0, 0.0],
                [9.0, 9.0, 9.0],
            ],
            triangles: vec![[0, 1, 2], [0, 0, 1], [0, 1, 3]],
        };
        let (cleaned, report) = clean_mesh(&mesh);
        assert_eq!(report.degenerate_triangles, 2);
        assert_eq!(report.unreferenced_vertices, 2);
        assert_eq!(cleaned.vertices.len(), 3);
        assert_eq!(cleaned.triangles, vec![[0, 1, 2]]);
    }
}
