//! Background meshes that are not primitives: the shelf unit, in world coordinates.

use crate::mesh::{TriMesh, subdivided_box};

/// Header lines for shelf.obj, with every number the mesh is built from.
pub const SHELF_DESCRIPTION: &[&str] = &[
    "shelf: cluttered shelf unit, one mesh, union of closed boxes, world coordinates (z up, metres)",
    "bottom board x [0.40, 0.75] y [-0.30, 0.30] z [0.08, 0.10] (top at z = 0.10)",
    "side panels x [0.40, 0.77] y [0.30, 0.32] and [-0.32, -0.30], z [0, 0.44] (they carry the boards)",
    "back wall x [0.75, 0.77] y [-0.30, 0.30] z [0, 0.44]; top board x [0.40, 0.75] y [-0.30, 0.30] z [0.42, 0.44]",
    "clutter: boxes 0.08 x 0.06 x 0.18 at x [0.52, 0.60], y [0.055, 0.115] and [-0.115, -0.055], z [0.10, 0.28];",
    "box 0.08 x 0.12 x 0.14 behind at x [0.64, 0.72], y [-0.06, 0.06], z [0.10, 0.24]",
];

pub fn shelf() -> TriMesh {
    let cell = 0.05;
    let b = |lo: [f64; 3], hi: [f64; 3]| subdivided_box(lo, hi, cell);
    TriMesh::merge(&[
        b([0.40, -0.30, 0.08], [0.75, 0.30, 0.10]),
        b([0.40, 0.30, 0.0], [0.77, 0.32, 0.44]),
        b([0.40, -0.32, 0.0], [0.77, -0.30, 0.44]),
        b([0.75, -0.30, 0.0], [0.77, 0.30, 0.44]),
        b([0.40, -0.30, 0.42], [0.75, 0.30, 0.44]),
        b([0.52, 0.055, 0.10], [0.60, 0.115, 0.28]),
        b([0.52, -0.115, 0.10], [0.60, -0.055, 0.28]),
        b([0.64, -0.06, 0.10], [0.72, 0.06, 0.24]),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::edge_defects;

    #[test]
    fn shelf_is_closed_shells() {
        let mesh = shelf();
        assert_eq!(edge_defects(&mesh), (0, 0));
        assert!(mesh.signed_volume() > 0.0);
        let (lo, hi) = mesh.bbox();
        assert_eq!((lo[2], hi[2]), (0.0, 0.44));
    }
}
