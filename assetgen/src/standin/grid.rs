//! A cubic voxel grid over an object: occupancy by winding number, exact Euclidean distance
//! transforms (for morphology with a ball), Gaussian smoothing.

use crate::mesh::{TriMesh, Vec3};

/// Cells of side `cell` from `origin`; the value of cell (i, j, k) is sampled at its centre.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub origin: Vec3,
    pub cell: f64,
    pub dims: [usize; 3],
}

impl Grid {
    /// A grid over `lo..hi` padded by `pad` on every side, with cells of side `cell`.
    pub fn covering(lo: Vec3, hi: Vec3, pad: f64, cell: f64) -> Grid {
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) + 2.0 * pad) / cell).ceil() as usize + 1);
        let origin = [0, 1, 2].map(|k| {
            let centre = 0.5 * (lo[k] + hi[k]);
            centre - 0.5 * dims[k] as f64 * cell
        });
        Grid { origin, cell, dims }
    }

    pub fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    pub fn centre(&self, i: usize, j: usize, k: usize) -> Vec3 {
        [
            self.origin[0] + (i as f64 + 0.5) * self.cell,
            self.origin[1] + (j as f64 + 0.5) * self.cell,
            self.origin[2] + (k as f64 + 0.5) * self.cell,
        ]
    }

    /// The flat index of the cell containing `p` (`None` outside the grid).
    pub fn cell_containing(&self, p: Vec3) -> Option<usize> {
        let mut at = [0usize; 3];
        for k in 0..3 {
            let f = ((p[k] - self.origin[k]) / self.cell).floor();
            if !(f >= 0.0 && f < self.dims[k] as f64) {
                return None;
            }
            at[k] = f as usize;
        }
        Some(self.index(at[0], at[1], at[2]))
    }

    /// The centre of the cell with flat index `index`.
    pub fn centre_of(&self, index: usize) -> Vec3 {
        let i = index % self.dims[0];
        let j = (index / self.dims[0]) % self.dims[1];
        let k = index / (self.dims[0] * self.dims[1]);
        self.centre(i, j, k)
    }

    /// Cells whose centre lies inside the closed mesh (winding number > 0), by casting one ray
    /// per (i, j) column along +z and counting signed crossings. Overlapping shells (a handle
    /// welded onto a cup) are a union, not an exclusive or.
    pub fn occupancy(&self, mesh: &TriMesh) -> Vec<bool> {
        let [nx, ny, nz] = self.dims;
        // Columns sit off the lattice by an irrational fraction of a cell so that no column
        // passes exactly through a vertex or an edge of a mesh built on a regular grid.
        let jitter = [
            self.cell * 0.000_123_456_789 * std::f64::consts::PI,
            self.cell * 0.000_987_654_321 * std::f64::consts::E,
        ];
        let column_x = |i: usize| self.origin[0] + (i as f64 + 0.5) * self.cell + jitter[0];
        let column_y = |j: usize| self.origin[1] + (j as f64 + 0.5) * self.cell + jitter[1];
        let mut crossings: Vec<Vec<(f64, i32)>> = vec![Vec::new(); nx * ny];
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
            let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            if area2 == 0.0 {
                continue;
            }
            let lo_x = a[0].min(b[0]).min(c[0]);
            let hi_x = a[0].max(b[0]).max(c[0]);
            let lo_y = a[1].min(b[1]).min(c[1]);
            let hi_y = a[1].max(b[1]).max(c[1]);
            let first = |lo: f64, o: f64, jitter: f64| {
                (((lo - o - jitter) / self.cell) - 0.5).ceil().max(0.0) as usize
            };
            let last = |hi: f64, o: f64, jitter: f64, n: usize| {
                let f = ((hi - o - jitter) / self.cell) - 0.5;
                if f < 0.0 {
                    None
                } else {
                    Some((f.floor() as usize).min(n - 1))
                }
            };
            let (Some(i1), Some(j1)) = (
                last(hi_x, self.origin[0], jitter[0], nx),
                last(hi_y, self.origin[1], jitter[1], ny),
            ) else {
                continue;
            };
            let (i0, j0) = (
                first(lo_x, self.origin[0], jitter[0]),
                first(lo_y, self.origin[1], jitter[1]),
            );
            // Seen from +z, a counter-clockwise triangle faces up: a ray going up leaves there.
            let sign = if area2 > 0.0 { -1 } else { 1 };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let (x, y) = (column_x(i), column_y(j));
                    let w_a = ((b[0] - x) * (c[1] - y) - (b[1] - y) * (c[0] - x)) / area2;
                    let w_b = ((c[0] - x) * (a[1] - y) - (c[1] - y) * (a[0] - x)) / area2;
                    let w_c = 1.0 - w_a - w_b;
                    if w_a < 0.0 || w_b < 0.0 || w_c < 0.0 {
                        continue;
                    }
                    let z = w_a * a[2] + w_b * b[2] + w_c * c[2];
                    crossings[j * nx + i].push((z, sign));
                }
            }
        }
        let mut inside = vec![false; self.cell_count()];
        for j in 0..ny {
            for i in 0..nx {
                let column = &mut crossings[j * nx + i];
                column.sort_by(|p, q| p.0.total_cmp(&q.0));
                let mut winding = 0;
                let mut next = 0;
                for k in 0..nz {
                    let z = self.origin[2] + (k as f64 + 0.5) * self.cell;
                    while next < column.len() && column[next].0 < z {
                        winding += column[next].1;
                        next += 1;
                    }
                    inside[self.index(i, j, k)] = winding > 0;
                }
            }
        }
        inside
    }

    /// Distance in metres from every cell centre to the nearest cell where `set` is true
    /// (0 inside the set; infinite when the set is empty).
    pub fn distance_to(&self, set: &[bool]) -> Vec<f64> {
        let mut squared: Vec<f64> = set
            .iter()
            .map(|&s| if s { 0.0 } else { f64::INFINITY })
            .collect();
        for axis in 0..3 {
            self.transform_axis(&mut squared, axis);
        }
        squared.iter().map(|s| s.sqrt() * self.cell).collect()
    }

    /// One pass of Felzenszwalb & Huttenlocher's exact squared distance transform along `axis`.
    fn transform_axis(&self, values: &mut [f64], axis: usize) {
        let n = self.dims[axis];
        let stride = match axis {
            0 => 1,
            1 => self.dims[0],
            _ => self.dims[0] * self.dims[1],
        };
        let (a, b) = match axis {
            0 => (self.dims[1], self.dims[2]),
            1 => (self.dims[0], self.dims[2]),
            _ => (self.dims[0], self.dims[1]),
        };
        let mut line = vec![0.0; n];
        let mut out = vec![0.0; n];
        let mut hull = vec![0usize; n];
        let mut bounds = vec![0.0; n + 1];
        for p in 0..a {
            for q in 0..b {
                let start = match axis {
                    0 => self.index(0, p, q),
                    1 => self.index(p, 0, q),
                    _ => self.index(p, q, 0),
                };
                for (x, value) in line.iter_mut().enumerate() {
                    *value = values[start + x * stride];
                }
                lower_envelope(&line, &mut out, &mut hull, &mut bounds);
                for (x, value) in out.iter().enumerate() {
                    values[start + x * stride] = *value;
                }
            }
        }
    }

    /// The cells within `radius` metres of `set` (dilation by a ball).
    pub fn dilate(&self, set: &[bool], radius: f64) -> Vec<bool> {
        self.distance_to(set)
            .into_iter()
            .map(|d| d <= radius + 1e-9)
            .collect()
    }

    /// The cells of `set` farther than `radius` from every cell outside it (erosion by a ball).
    pub fn erode(&self, set: &[bool], radius: f64) -> Vec<bool> {
        let outside: Vec<bool> = set.iter().map(|&s| !s).collect();
        self.distance_to(&outside)
            .into_iter()
            .map(|d| d > radius + 1e-9)
            .collect()
    }

    /// `values` at `p` by trilinear interpolation of the cell centres (clamped to the grid).
    pub fn sample(&self, values: &[f64], p: Vec3) -> f64 {
        let mut base = [0usize; 3];
        let mut frac = [0.0f64; 3];
        for k in 0..3 {
            let top = self.dims[k].saturating_sub(1);
            let f = ((p[k] - self.origin[k]) / self.cell - 0.5).clamp(0.0, top as f64);
            base[k] = (f.floor() as usize).min(top.saturating_sub(1));
            frac[k] = if top == 0 { 0.0 } else { f - base[k] as f64 };
        }
        let mut sum = 0.0;
        for corner in 0..8usize {
            let mut at = base;
            let mut weight = 1.0;
            for k in 0..3 {
                if corner >> k & 1 == 1 {
                    at[k] = (at[k] + 1).min(self.dims[k] - 1);
                    weight *= frac[k];
                } else {
                    weight *= 1.0 - frac[k];
                }
            }
            if weight > 0.0 {
                sum += weight * values[self.index(at[0], at[1], at[2])];
            }
        }
        sum
    }

    /// A separable Gaussian blur of `values` with standard deviation `sigma` metres (cells
    /// beyond the border count as 0).
    pub fn blur(&self, values: &[f64], sigma: f64) -> Vec<f64> {
        let sigma_cells = sigma / self.cell;
        if sigma_cells < 1e-3 {
            return values.to_vec();
        }
        let radius = (3.0 * sigma_cells).ceil() as i64;
        let weights: Vec<f64> = (-radius..=radius)
            .map(|d| (-(d * d) as f64 / (2.0 * sigma_cells * sigma_cells)).exp())
            .collect();
        let total: f64 = weights.iter().sum();
        let weights: Vec<f64> = weights.iter().map(|w| w / total).collect();
        let mut current = values.to_vec();
        for axis in 0..3 {
            let mut next = vec![0.0; current.len()];
            let n = self.dims[axis] as i64;
            for k in 0..self.dims[2] {
                for j in 0..self.dims[1] {
                    for i in 0..self.dims[0] {
                        let at = [i as i64, j as i64, k as i64];
                        let mut sum = 0.0;
                        for (w, d) in weights.iter().zip(-radius..=radius) {
                            let mut p = at;
                            p[axis] += d;
                            if p[axis] < 0 || p[axis] >= n {
                                continue;
                            }
                            sum += w * current
                                [self.index(p[0] as usize, p[1] as usize, p[2] as usize)];
                        }
                        next[self.index(i, j, k)] = sum;
                    }
                }
            }
            current = next;
        }
        current
    }
}

/// The 1-D squared distance transform of `f` (in cells²) into `out`: the lower envelope of the
/// parabolas (x − q)² + f(q).
fn lower_envelope(f: &[f64], out: &mut [f64], hull: &mut [usize], bounds: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    let mut first = None;
    for (q, value) in f.iter().enumerate() {
        if value.is_finite() {
            first = Some(q);
            break;
        }
    }
    let Some(first) = first else {
        out.iter_mut().for_each(|o| *o = f64::INFINITY);
        return;
    };
    hull[0] = first;
    bounds[0] = f64::NEG_INFINITY;
    bounds[1] = f64::INFINITY;
    for q in first + 1..n {
        if !f[q].is_finite() {
            continue;
        }
        let s = loop {
            let v = hull[k];
            let s = ((f[q] + (q * q) as f64) - (f[v] + (v * v) as f64)) / (2.0 * (q - v) as f64);
            // bounds[0] is −∞, so k never passes below 0.
            if s <= bounds[k] {
                k -= 1;
            } else {
                break s;
            }
        };
        k += 1;
        hull[k] = q;
        bounds[k] = s;
        bounds[k + 1] = f64::INFINITY;
    }
    let mut k = 0usize;
    for (x, o) in out.iter_mut().enumerate() {
        while bounds[k + 1] < x as f64 {
            k += 1;
        }
        let v = hull[k];
        let d = x as f64 - v as f64;
        *o = d * d + f[v];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::subdivided_box;

    #[test]
    fn a_box_fills_the_cells_inside_it() {
        let mesh = subdivided_box([-0.05, -0.03, -0.02], [0.05, 0.03, 0.02], 0.01);
        let grid = Grid::covering([-0.05, -0.03, -0.02], [0.05, 0.03, 0.02], 0.01, 0.002);
        let occupied = grid.occupancy(&mesh);
        let volume = occupied.iter().filter(|&&o| o).count() as f64 * grid.cell.powi(3);
        assert!(
            (volume - 0.1 * 0.06 * 0.04).abs() < 0.05 * 0.1 * 0.06 * 0.04,
            "{volume}"
        );
        let centre = grid.index(grid.dims[0] / 2, grid.dims[1] / 2, grid.dims[2] / 2);
        assert!(occupied[centre]);
        assert!(!occupied[0]);
    }

    #[test]
    fn overlapping_shells_are_a_union() {
        let a = subdivided_box([-0.05, -0.05, -0.05], [0.02, 0.05, 0.05], 0.1);
        let b = subdivided_box([-0.02, -0.05, -0.05], [0.05, 0.05, 0.05], 0.1);
        let both = TriMesh::merge(&[a, b]);
        let grid = Grid::covering([-0.05; 3], [0.05; 3], 0.01, 0.005);
        let occupied = grid.occupancy(&both);
        let centre = grid.index(grid.dims[0] / 2, grid.dims[1] / 2, grid.dims[2] / 2);
        assert!(occupied[centre], "the overlap is inside");
    }

    #[test]
    fn the_distance_transform_is_euclidean() {
        let grid = Grid {
            origin: [0.0; 3],
            cell: 1.0,
            dims: [9, 9, 9],
        };
        let mut set = vec![false; grid.cell_count()];
        set[grid.index(4, 4, 4)] = true;
        let d = grid.distance_to(&set);
        assert_eq!(d[grid.index(4, 4, 4)], 0.0);
        assert!((d[grid.index(7, 4, 4)] - 3.0).abs() < 1e-12);
        assert!((d[grid.index(6, 6, 5)] - 3.0).abs() < 1e-12);
        assert!((d[grid.index(0, 0, 0)] - 48f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn the_blur_preserves_the_total() {
        let grid = Grid {
            origin: [0.0; 3],
            cell: 1.0,
            dims: [21, 21, 21],
        };
        let mut values = vec![0.0; grid.cell_count()];
        values[grid.index(10, 10, 10)] = 1.0;
        let blurred = grid.blur(&values, 1.5);
        let total: f64 = blurred.iter().sum();
        assert!((total - 1.0).abs() < 1e-9);
        assert!(blurred[grid.index(10, 10, 10)] < 0.1);
    }
}
