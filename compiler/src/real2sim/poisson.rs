//! The ZB-NoPrior baseline mesh: screened Poisson surface reconstruction (Kazhdan & Hoppe 2013)
//! of the single-view partial cloud, with no shape prior, closed into a watertight, outward-wound
//! mesh.
//!
//! Solved here on a regular grid over the cloud's bounding box plus a margin: the oriented
//! samples are splatted (trilinearly) into a vector field V pointing into the object, and the
//! indicator χ solves the screened Poisson equation −Δχ + α·SᵀS·χ = −∇·V + α·Sᵀ·iso (S: the
//! trilinear interpolation at the samples; iso: the mean of the unscreened χ there) by
//! conjugate gradients, χ = 0 on the grid's boundary. The iso-surface is extracted on the same
//! grid by marching tetrahedra (a Kuhn split of every cube, consistent between neighbours, so the
//! piecewise-linear level set is a closed manifold) with every node on the grid's boundary forced
//! outside. The unseen back is whatever Poisson makes of it, cut off by that box.
//!
//! The `poisson_reconstruction` crate (an adaptive octree solver) was used before: 10 s for a
//! bowl at its depth 4 on this machine, with vertices up to 7.7 mm off a test sphere; the grid
//! solver takes tens of milliseconds (docs/benchmarks.md).

use std::collections::{BTreeMap, HashMap};

use crate::inputs::mesh::TriMesh;
use crate::real2sim::cloud::PointCloud;

/// Poisson needs a few dozen oriented samples to have a surface to fit.
pub const MIN_POINTS: usize = 20;

/// Tuning for [`poisson_mesh`]; the defaults suit objects 5–30 cm across seen with 2k–40k points.
#[derive(Debug, Clone, PartialEq)]
pub struct PoissonOptions {
    /// Edge of the voxel grid the cloud is averaged onto first (metres): bounds the run time by
    /// the object's surface area rather than by the camera's resolution.
    pub voxel_size: f64,
    /// Screening weight α (in the unit-box convention of Kazhdan & Hoppe): how strongly the
    /// surface is pulled through the samples (0 = plain Poisson, which shrinks and smooths).
    pub screening: f64,
    /// Cells along the longest side of the grid.
    pub grid_resolution: usize,
    /// How far the grid reaches beyond the cloud's bounding box (metres): room for Poisson to
    /// close the back, and the hard limit of the result.
    pub margin: f64,
    /// Conjugate-gradient iterations per solve, at most.
    pub max_iterations: usize,
}

impl Default for PoissonOptions {
    fn default() -> Self {
        Self {
            voxel_size: 0.004,
            screening: 4.0,
            grid_resolution: 48,
            margin: 0.015,
            max_iterations: 400,
        }
    }
}

/// Why no Poisson mesh could be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoissonError {
    #[error(
        "the point cloud has {points} usable points after subsampling, fewer than the {minimum} Poisson needs; check the object mask and the depth image"
    )]
    TooFewPoints { points: usize, minimum: usize },
    #[error("Poisson reconstruction found no surface: {reason}")]
    Degenerate { reason: String },
    #[error("invalid Poisson options: {reason}")]
    InvalidOptions { reason: String },
}

/// A closed, outward-wound triangle mesh of the cloud by screened Poisson reconstruction.
///
/// Keeps the largest closed shell (by volume): stray blobs where Poisson is unconstrained are
/// dropped. The result lies within the cloud's bounding box expanded by `options.margin`.
pub fn poisson_mesh(cloud: &PointCloud, options: &PoissonOptions) -> Result<TriMesh, PoissonError> {
    check_options(options)?;
    let samples = voxel_subsample(cloud, options.voxel_size);
    if samples.points.len() < MIN_POINTS {
        return Err(PoissonError::TooFewPoints {
            points: samples.points.len(),
            minimum: MIN_POINTS,
        });
    }
    let (lo, hi) = bounds(&samples.points);
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    if extent < 2.0 * options.voxel_size {
        return Err(PoissonError::Degenerate {
            reason: format!("the cloud spans only {extent:.4} m"),
        });
    }
    let grid = Grid::around(lo, hi, options.margin, options.grid_resolution);
    let chi = solve_indicator(&grid, &samples, options);
    if !chi.iter().all(|v| v.is_finite()) {
        return Err(PoissonError::Degenerate {
            reason: "the solver diverged on this cloud".into(),
        });
    }
    let iso = mean_at_samples(&grid, &chi, &samples.points);
    let implicit = |p: [f64; 3]| interpolate(&grid, &chi, p) - iso;
    let outside_sign = outside_sign(&samples, options.voxel_size, &implicit);
    let field = |p: [f64; 3]| outside_sign * implicit(p);
    let mesh = extract_closed_surface(&grid, &field, &samples.points);
    largest_shell(&mesh).ok_or_else(|| PoissonError::Degenerate {
        reason: "the implicit function has no closed level set inside the cloud's bounds".into(),
    })
}

/// The trilinear weights of `p` on the grid: the 8 nodes of its cell and their weights.
fn trilinear(grid: &Grid, p: [f64; 3]) -> [(usize, f64); 8] {
    let nodes = grid.nodes();
    let mut base = [0usize; 3];
    let mut frac = [0.0f64; 3];
    for k in 0..3 {
        let u = ((p[k] - grid.origin[k]) / grid.cell).clamp(0.0, grid.cells[k] as f64 - 1e-9);
        base[k] = (u.floor() as usize).min(nodes[k] - 2);
        frac[k] = u - base[k] as f64;
    }
    std::array::from_fn(|corner| {
        let node: [usize; 3] = std::array::from_fn(|k| base[k] + (corner >> k & 1));
        let weight: f64 = (0..3)
            .map(|k| {
                if corner >> k & 1 == 1 {
                    frac[k]
                } else {
                    1.0 - frac[k]
                }
            })
            .product();
        (grid.node_id(node), weight)
    })
}

fn interpolate(grid: &Grid, values: &[f64], p: [f64; 3]) -> f64 {
    trilinear(grid, p)
        .iter()
        .map(|&(id, w)| w * values[id])
        .sum()
}

fn mean_at_samples(grid: &Grid, values: &[f64], points: &[[f64; 3]]) -> f64 {
    points
        .iter()
        .map(|&p| interpolate(grid, values, p))
        .sum::<f64>()
        / points.len().max(1) as f64
}

/// The indicator χ on the grid's nodes (unit-box coordinates: the grid's longest side is 1),
/// zero on the boundary: first plain Poisson, then screened towards its mean at the samples.
fn solve_indicator(grid: &Grid, samples: &PointCloud, options: &PoissonOptions) -> Vec<f64> {
    let nodes = grid.nodes();
    let count = nodes[0] * nodes[1] * nodes[2];
    let h = 1.0 / options.grid_resolution as f64;
    // Each sample stands for a voxel's area of surface, in unit-box units.
    let box_side = grid.cell * options.grid_resolution as f64;
    let area = (options.voxel_size / box_side).powi(2);
    let weights: Vec<[(usize, f64); 8]> =
        samples.points.iter().map(|&p| trilinear(grid, p)).collect();
    // V: the inward normals, as a density (per unit volume).
    let mut field = vec![[0.0f64; 3]; count];
    for (w, n) in weights.iter().zip(&samples.normals) {
        for &(id, wt) in w {
            for k in 0..3 {
                field[id][k] -= wt * n[k] * area / (h * h * h);
            }
        }
    }
    let stride = [1, nodes[0], nodes[0] * nodes[1]];
    let interior = |id: usize| {
        let node = [
            id % nodes[0],
            (id / nodes[0]) % nodes[1],
            id / (nodes[0] * nodes[1]),
        ];
        (0..3).all(|k| node[k] > 0 && node[k] + 1 < nodes[k])
    };
    let is_interior: Vec<bool> = (0..count).map(interior).collect();
    // The right-hand side −∇·V (central differences).
    let mut rhs = vec![0.0; count];
    for id in 0..count {
        if !is_interior[id] {
            continue;
        }
        let divergence: f64 = (0..3)
            .map(|k| (field[id + stride[k]][k] - field[id - stride[k]][k]) / (2.0 * h))
            .sum();
        rhs[id] = -divergence;
    }
    // A·x = −Δx (7-point, Dirichlet zero outside the interior) + α·SᵀS·x.
    let apply = |x: &[f64], alpha: f64, out: &mut [f64]| {
        for id in 0..count {
            out[id] = if is_interior[id] {
                let mut sum = 6.0 * x[id];
                for k in 0..3 {
                    sum -= x[id + stride[k]] + x[id - stride[k]];
                }
                sum / (h * h)
            } else {
                0.0
            };
        }
        if alpha > 0.0 {
            for w in &weights {
                let value: f64 = w.iter().map(|&(id, wt)| wt * x[id]).sum();
                for &(id, wt) in w {
                    if is_interior[id] {
                        out[id] += alpha * wt * value;
                    }
                }
            }
        }
    };
    let mut chi = vec![0.0; count];
    conjugate_gradient(&apply, 0.0, &rhs, &mut chi, options.max_iterations);
    if options.screening > 0.0 {
        let iso = mean_at_samples(grid, &chi, &samples.points);
        // α per sample, as Kazhdan & Hoppe weight the screening by the samples' area.
        let alpha = options.screening * area / (h * h * h);
        let mut screened = rhs.clone();
        for w in &weights {
            for &(id, wt) in w {
                if is_interior[id] {
                    screened[id] += alpha * wt * iso;
                }
            }
        }
        conjugate_gradient(&apply, alpha, &screened, &mut chi, options.max_iterations);
    }
    chi
}

/// Conjugate gradients on the symmetric positive definite `apply(·, alpha)`, from `x`, until
/// the residual falls by 1e-8 or `iterations` run out.
fn conjugate_gradient(
    apply: &impl Fn(&[f64], f64, &mut [f64]),
    alpha: f64,
    b: &[f64],
    x: &mut [f64],
    iterations: usize,
) {
    let n = b.len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut ax = vec![0.0; n];
    apply(x, alpha, &mut ax);
    let mut r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let mut p = r.clone();
    let mut rr = dot(&r, &r);
    let stop = 1e-16 * dot(b, b).max(1e-300);
    let mut ap = vec![0.0; n];
    for _ in 0..iterations {
        if rr <= stop {
            break;
        }
        apply(&p, alpha, &mut ap);
        let pap = dot(&p, &ap);
        if pap.is_nan() || pap <= 0.0 {
            break;
        }
        let step = rr / pap;
        for i in 0..n {
            x[i] += step * p[i];
            r[i] -= step * ap[i];
        }
        let next = dot(&r, &r);
        let beta = next / rr;
        rr = next;
        for i in 0..n {
            p[i] = r[i] + beta * p[i];
        }
    }
}

fn check_options(options: &PoissonOptions) -> Result<(), PoissonError> {
    let problem = if !(options.voxel_size > 0.0 && options.voxel_size.is_finite()) {
        Some("voxel_size must be a positive length")
    } else if !(options.margin >= 0.0 && options.margin.is_finite()) {
        Some("margin must be a non-negative length")
    } else if !(4..=256).contains(&options.grid_resolution) {
        Some("grid_resolution must be between 4 and 256")
    } else if !(options.screening >= 0.0 && options.screening.is_finite()) {
        Some("screening must be non-negative")
    } else if options.max_iterations == 0 {
        Some("max_iterations must be positive")
    } else {
        None
    };
    match problem {
        Some(reason) => Err(PoissonError::InvalidOptions {
            reason: reason.into(),
        }),
        None => Ok(()),
    }
}

/// Averages points and normals per voxel (in voxel order, so the result is deterministic);
/// drops non-finite samples and voxels whose normals cancel out.
fn voxel_subsample(cloud: &PointCloud, voxel: f64) -> PointCloud {
    let mut cells: BTreeMap<[i64; 3], ([f64; 3], [f64; 3], f64)> = BTreeMap::new();
    for (p, n) in cloud.points.iter().zip(&cloud.normals) {
        if !p.iter().chain(n).all(|x| x.is_finite()) {
            continue;
        }
        let key = p.map(|x| (x / voxel).floor() as i64);
        let cell = cells.entry(key).or_insert(([0.0; 3], [0.0; 3], 0.0));
        for k in 0..3 {
            cell.0[k] += p[k];
            cell.1[k] += n[k];
        }
        cell.2 += 1.0;
    }
    let mut out = PointCloud::default();
    for (sum_p, sum_n, count) in cells.into_values() {
        let length = sum_n.iter().map(|x| x * x).sum::<f64>().sqrt();
        if length > 1e-6 * count {
            out.points.push(sum_p.map(|x| x / count));
            out.normals.push(sum_n.map(|x| x / length));
        }
    }
    out
}

fn bounds(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// +1 or −1: the sign the implicit function takes outside the object. The samples' normals face
/// the camera, so stepping along them leaves the object; this avoids relying on the crate's sign
/// convention.
fn outside_sign(samples: &PointCloud, step: f64, implicit: &impl Fn([f64; 3]) -> f64) -> f64 {
    let rise: f64 = samples
        .points
        .iter()
        .zip(&samples.normals)
        .map(|(p, n)| {
            let ahead = std::array::from_fn(|k| p[k] + step * n[k]);
            let behind = std::array::from_fn(|k| p[k] - step * n[k]);
            implicit(ahead) - implicit(behind)
        })
        .sum();
    if rise >= 0.0 { 1.0 } else { -1.0 }
}

/// A regular grid of `cells[k]` cells of edge `cell` from `origin`.
struct Grid {
    origin: [f64; 3],
    cell: f64,
    cells: [usize; 3],
}

impl Grid {
    fn around(lo: [f64; 3], hi: [f64; 3], margin: f64, resolution: usize) -> Self {
        let origin = lo.map(|x| x - margin);
        let size: [f64; 3] = std::array::from_fn(|k| hi[k] - lo[k] + 2.0 * margin);
        let cell = size.iter().fold(0.0, |a: f64, &b| a.max(b)) / resolution as f64;
        let cells = size.map(|s| ((s / cell).ceil() as usize).max(1));
        Self {
            origin,
            cell,
            cells,
        }
    }

    fn nodes(&self) -> [usize; 3] {
        self.cells.map(|c| c + 1)
    }

    fn node_id(&self, node: [usize; 3]) -> usize {
        let n = self.nodes();
        (node[2] * n[1] + node[1]) * n[0] + node[0]
    }

    fn position(&self, node: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|k| self.origin[k] + self.cell * node[k] as f64)
    }

    fn on_boundary(&self, node: [usize; 3]) -> bool {
        (0..3).any(|k| node[k] == 0 || node[k] == self.cells[k])
    }
}

/// Cubes per coarse block: the field is evaluated exactly only in blocks the surface may cross.
const BLOCK: usize = 4;

/// The field's value at each grid node, evaluated lazily: exactly inside (the closure of) blocks
/// the surface may cross, and the block's uniform sign elsewhere. Every node gets one value
/// whichever cube asks, which keeps the extracted surface closed.
struct NodeValues<'a, F: Fn([f64; 3]) -> f64> {
    grid: &'a Grid,
    field: &'a F,
    values: Vec<f64>,
    blocks: [usize; 3],
    active: Vec<bool>,
    block_sign: Vec<f64>,
}

impl<'a, F: Fn([f64; 3]) -> f64> NodeValues<'a, F> {
    fn new(grid: &'a Grid, field: &'a F, samples: &[[f64; 3]]) -> Self {
        let nodes = grid.nodes();
        let blocks = grid.cells.map(|c| c.div_ceil(BLOCK));
        let block_count = blocks[0] * blocks[1] * blocks[2];
        let mut this = Self {
            grid,
            field,
            values: vec![f64::NAN; nodes[0] * nodes[1] * nodes[2]],
            blocks,
            active: vec![false; block_count],
            block_sign: vec![1.0; block_count],
        };
        for p in samples {
            let block: [usize; 3] = std::array::from_fn(|k| {
                let cell = ((p[k] - grid.origin[k]) / grid.cell).floor().max(0.0) as usize;
                (cell / BLOCK).min(blocks[k] - 1)
            });
            let id = this.block_id(block);
            this.active[id] = true;
        }
        for bz in 0..blocks[2] {
            for by in 0..blocks[1] {
                for bx in 0..blocks[0] {
                    let block = [bx, by, bz];
                    let corner_values: Vec<f64> = (0..8)
                        .map(|c| this.exact(this.block_corner(block, c)))
                        .collect();
                    let id = this.block_id(block);
                    let inside = corner_values.iter().filter(|&&v| v < 0.0).count();
                    this.block_sign[id] = if inside > 0 { -1.0 } else { 1.0 };
                    if inside != 0 && inside != 8 {
                        this.active[id] = true;
                    }
                }
            }
        }
        this
    }

    fn block_id(&self, block: [usize; 3]) -> usize {
        (block[2] * self.blocks[1] + block[1]) * self.blocks[0] + block[0]
    }

    fn block_corner(&self, block: [usize; 3], corner: usize) -> [usize; 3] {
        std::array::from_fn(|k| ((block[k] + (corner >> k & 1)) * BLOCK).min(self.grid.cells[k]))
    }

    /// The field at a node, boundary nodes forced outside, cached.
    fn exact(&mut self, node: [usize; 3]) -> f64 {
        let id = self.grid.node_id(node);
        if self.values[id].is_nan() {
            self.values[id] = if self.grid.on_boundary(node) {
                1.0
            } else {
                let value = (self.field)(self.grid.position(node));
                if value.is_finite() { value } else { 1.0 }
            };
        }
        self.values[id]
    }

    /// The blocks whose closure holds the node (up to two per axis).
    fn containing_blocks(&self, node: [usize; 3]) -> Vec<[usize; 3]> {
        let ranges: [Vec<usize>; 3] = std::array::from_fn(|k| {
            let b = node[k] / BLOCK;
            let mut r = Vec::with_capacity(2);
            if node[k].is_multiple_of(BLOCK) && b > 0 {
                r.push(b - 1);
            }
            if b < self.blocks[k] {
                r.push(b);
            }
            r
        });
        let mut out = Vec::new();
        for &z in &ranges[2] {
            for &y in &ranges[1] {
                for &x in &ranges[0] {
                    out.push([x, y, z]);
                }
            }
        }
        out
    }

    fn value(&mut self, node: [usize; 3]) -> f64 {
        let blocks = self.containing_blocks(node);
        if blocks.iter().any(|&b| self.active[self.block_id(b)]) {
            return self.exact(node);
        }
        // Inactive blocks sharing a node share a corner of uniform sign: any one will do.
        blocks
            .first()
            .map_or(1.0, |&b| self.block_sign[self.block_id(b)])
    }
}

/// The Kuhn split of a unit cube into six tetrahedra around its main diagonal: the same split in
/// every cube, so neighbouring cubes cut their shared faces along the same diagonal.
const KUHN_AXIS_ORDERS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// Marching tetrahedra of the field's zero level set (negative = inside) over every cube that
/// touches a block the surface may cross.
fn extract_closed_surface(
    grid: &Grid,
    field: &impl Fn([f64; 3]) -> f64,
    samples: &[[f64; 3]],
) -> TriMesh {
    let mut values = NodeValues::new(grid, field, samples);
    let mut mesh = TriMesh::default();
    let mut vertex_on_edge: HashMap<(usize, usize), u32> = HashMap::new();
    let blocks = values.blocks;
    let mut cube_wanted = vec![false; grid.cells[0] * grid.cells[1] * grid.cells[2]];
    for bz in 0..blocks[2] {
        for by in 0..blocks[1] {
            for bx in 0..blocks[0] {
                if !values.active[values.block_id([bx, by, bz])] {
                    continue;
                }
                // The block and its neighbours: cubes next to exact nodes can change sign.
                let block = [bx, by, bz];
                let first: [usize; 3] =
                    std::array::from_fn(|k| (block[k] * BLOCK).saturating_sub(BLOCK));
                let last: [usize; 3] =
                    std::array::from_fn(|k| ((block[k] + 2) * BLOCK).min(grid.cells[k]));
                for z in first[2]..last[2] {
                    for y in first[1]..last[1] {
                        for x in first[0]..last[0] {
                            cube_wanted[(z * grid.cells[1] + y) * grid.cells[0] + x] = true;
                        }
                    }
                }
            }
        }
    }
    for z in 0..grid.cells[2] {
        for y in 0..grid.cells[1] {
            for x in 0..grid.cells[0] {
                if cube_wanted[(z * grid.cells[1] + y) * grid.cells[0] + x] {
                    march_cube(grid, &mut values, [x, y, z], &mut mesh, &mut vertex_on_edge);
                }
            }
        }
    }
    mesh
}

fn march_cube<F: Fn([f64; 3]) -> f64>(
    grid: &Grid,
    values: &mut NodeValues<'_, F>,
    cube: [usize; 3],
    mesh: &mut TriMesh,
    vertex_on_edge: &mut HashMap<(usize, usize), u32>,
) {
    for axes in KUHN_AXIS_ORDERS {
        let mut corners = [cube; 4];
        for step in 0..3 {
            corners[step + 1] = corners[step];
            corners[step + 1][axes[step]] += 1;
        }
        let tet: [([usize; 3], f64); 4] = corners.map(|node| (node, values.value(node)));
        march_tetrahedron(grid, &tet, mesh, vertex_on_edge);
    }
}

fn march_tetrahedron(
    grid: &Grid,
    tet: &[([usize; 3], f64); 4],
    mesh: &mut TriMesh,
    vertex_on_edge: &mut HashMap<(usize, usize), u32>,
) {
    let (inside, outside): (Vec<usize>, Vec<usize>) = (0..4).partition(|&i| tet[i].1 < 0.0);
    if inside.is_empty() || outside.is_empty() {
        return;
    }
    let mut vertex = |i: usize, o: usize| -> u32 {
        let (a, b) = (grid.node_id(tet[i].0), grid.node_id(tet[o].0));
        *vertex_on_edge
            .entry((a.min(b), a.max(b)))
            .or_insert_with(|| {
                // Keep vertices off the nodes so no triangle collapses to zero area.
                let t = (tet[i].1 / (tet[i].1 - tet[o].1)).clamp(0.01, 0.99);
                let (pi, po) = (grid.position(tet[i].0), grid.position(tet[o].0));
                mesh.vertices
                    .push(std::array::from_fn(|k| pi[k] + t * (po[k] - pi[k])));
                (mesh.vertices.len() - 1) as u32
            })
    };
    let triangles: Vec<[u32; 3]> = match (inside.as_slice(), outside.as_slice()) {
        ([i], [a, b, c]) => vec![[vertex(*i, *a), vertex(*i, *b), vertex(*i, *c)]],
        ([a, b, c], [o]) => vec![[vertex(*a, *o), vertex(*b, *o), vertex(*c, *o)]],
        ([i0, i1], [o0, o1]) => {
            let quad = [
                vertex(*i0, *o0),
                vertex(*i0, *o1),
                vertex(*i1, *o1),
                vertex(*i1, *o0),
            ];
            vec![[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
        }
        _ => Vec::new(),
    };
    // Wind each triangle so its normal runs from the inside corners towards the outside ones:
    // along the gradient of the linear field in this tetrahedron.
    let centroid = |set: &[usize]| -> [f64; 3] {
        let mut c = [0.0; 3];
        for &i in set {
            let p = grid.position(tet[i].0);
            for k in 0..3 {
                c[k] += p[k] / set.len() as f64;
            }
        }
        c
    };
    let (c_in, c_out) = (centroid(&inside), centroid(&outside));
    let outward: [f64; 3] = std::array::from_fn(|k| c_out[k] - c_in[k]);
    for [a, b, c] in triangles {
        let [pa, pb, pc] = [a, b, c].map(|v| mesh.vertices[v as usize]);
        let normal = cross(sub(pb, pa), sub(pc, pa));
        if dot(normal, outward) >= 0.0 {
            mesh.triangles.push([a, b, c]);
        } else {
            mesh.triangles.push([a, c, b]);
        }
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The connected shell with the largest enclosed volume, vertices renumbered in order of use;
/// `None` when there is no shell enclosing any volume.
fn largest_shell(mesh: &TriMesh) -> Option<TriMesh> {
    let mut parent: Vec<usize> = (0..mesh.vertices.len()).collect();
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    for t in &mesh.triangles {
        let r0 = root(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let r = root(&mut parent, v as usize);
            parent[r] = r0;
        }
    }
    let mut volume_of_root: BTreeMap<usize, f64> = BTreeMap::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        *volume_of_root
            .entry(root(&mut parent, t[0] as usize))
            .or_default() += dot(a, cross(b, c)) / 6.0;
    }
    let (&best, &volume) = volume_of_root
        .iter()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(a.0)))?;
    if volume <= 0.0 {
        return None;
    }
    let mut new_index = vec![u32::MAX; mesh.vertices.len()];
    let mut shell = TriMesh::default();
    for t in &mesh.triangles {
        if root(&mut parent, t[0] as usize) != best {
            continue;
        }
        let triangle = t.map(|v| {
            let slot = &mut new_index[v as usize];
            if *slot == u32::MAX {
                shell.vertices.push(mesh.vertices[v as usize]);
                *slot = (shell.vertices.len() - 1) as u32;
            }
            *slot
        });
        shell.triangles.push(triangle);
    }
    Some(shell)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a sphere by the golden-angle spiral, kept where `keep(normal)` holds.
    fn sphere_cloud(radius: f64, count: usize, keep: impl Fn([f64; 3]) -> bool) -> PointCloud {
        let mut cloud = PointCloud::default();
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for i in 0..count {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / count as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            let n = [r * a.cos(), r * a.sin(), z];
            if keep(n) {
                cloud
                    .points
                    .push([0.3 + radius * n[0], radius * n[1], 0.1 + radius * n[2]]);
                cloud.normals.push(n);
            }
        }
        cloud
    }

    fn edge_uses(mesh: &TriMesh) -> HashMap<(u32, u32), (u32, u32)> {
        let mut uses: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let entry = uses.entry((a.min(b), a.max(b))).or_default();
                if a < b {
                    entry.0 += 1;
                } else {
                    entry.1 += 1;
                }
            }
        }
        uses
    }

    fn assert_watertight_outward(mesh: &TriMesh) {
        assert!(!mesh.triangles.is_empty());
        for (edge, (forward, backward)) in edge_uses(mesh) {
            assert_eq!((forward, backward), (1, 1), "edge {edge:?}");
        }
        let volume: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
                dot(a, cross(b, c)) / 6.0
            })
            .sum();
        assert!(volume > 0.0, "volume {volume}");
    }

    #[test]
    fn a_whole_sphere_gives_a_watertight_mesh() {
        let cloud = sphere_cloud(0.05, 8000, |_| true);
        let mesh = poisson_mesh(&cloud, &PoissonOptions::default()).unwrap();
        assert_watertight_outward(&mesh);
    }

    #[test]
    fn a_whole_sphere_gives_a_mesh_on_the_sphere() {
        let cloud = sphere_cloud(0.05, 8000, |_| true);
        let mesh = poisson_mesh(&cloud, &PoissonOptions::default()).unwrap();
        let worst = mesh
            .vertices
            .iter()
            .map(|v| {
                let d = sub(*v, [0.3, 0.0, 0.1]);
                (dot(d, d).sqrt() - 0.05).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst < 0.003, "worst distance from the sphere {worst}");
    }

    #[test]
    fn a_half_sphere_gives_a_watertight_mesh_inside_the_cloud_bounds() {
        // The camera looks from +x: only the half facing it is seen.
        let cloud = sphere_cloud(0.05, 8000, |n| n[0] > 0.0);
        let mesh = poisson_mesh(&cloud, &PoissonOptions::default()).unwrap();
        assert_watertight_outward(&mesh);
        let (lo, hi) = bounds(&cloud.points);
        for v in &mesh.vertices {
            for k in 0..3 {
                assert!(v[k] > lo[k] - 0.02 && v[k] < hi[k] + 0.02, "{v:?}");
            }
        }
    }

    #[test]
    fn the_same_cloud_gives_the_same_mesh() {
        let cloud = sphere_cloud(0.04, 3000, |n| n[2] > -0.2);
        let options = PoissonOptions::default();
        assert_eq!(
            poisson_mesh(&cloud, &options).unwrap(),
            poisson_mesh(&cloud, &options).unwrap()
        );
    }

    #[test]
    fn a_handful_of_points_is_too_few() {
        let cloud = sphere_cloud(0.05, 10, |_| true);
        assert_eq!(
            poisson_mesh(&cloud, &PoissonOptions::default()),
            Err(PoissonError::TooFewPoints {
                points: 10,
                minimum: MIN_POINTS
            })
        );
    }

    #[test]
    fn a_cloud_in_one_spot_is_degenerate() {
        let cloud = PointCloud {
            points: vec![[0.1, 0.2, 0.3]; 100],
            normals: vec![[0.0, 0.0, 1.0]; 100],
        };
        // One voxel: too few samples, whatever the count before subsampling.
        assert!(matches!(
            poisson_mesh(&cloud, &PoissonOptions::default()),
            Err(PoissonError::TooFewPoints { points: 1, .. })
        ));
    }

    #[test]
    #[ignore = "timing; run with --release -- --ignored --nocapture"]
    fn time_ten_thousand_points() {
        let cloud = sphere_cloud(0.08, 20000, |n| n[0] > 0.0);
        let start = std::time::Instant::now();
        let mesh = poisson_mesh(&cloud, &PoissonOptions::default()).unwrap();
        println!(
            "poisson_mesh: {} points -> {} triangles in {:?}",
            cloud.points.len(),
            mesh.triangles.len(),
            start.elapsed()
        );
    }
}
