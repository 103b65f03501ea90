//! The image-to-3D stand-in: a mesh made from the task's view the way single-image models err.
//!
//! A real image-to-3D model (InstantMesh, TripoSR, SF3D, ...) reproduces the side the camera saw,
//! invents the side it did not — plausibly, often close to a mirror image of the seen side —
//! drifts in proportions (most along the viewing direction, which one image does not measure),
//! thickens, merges or loses thin parts, smooths the surface and outputs an arbitrary scale.
//! [`from_view`] does each of those steps explicitly, on a voxel grid of the object frame:
//!
//! 1. **Keep what the camera saw.** Every cell is classified against the view's noise-free
//!    render (`view::classify`). Where the view observed space — in front of the seen surface
//!    or on it — the cell takes the true occupancy.
//! 2. **Invent the unseen side by reflection.** Mirror planes of the *seen* surface are found
//!    from the view alone (`view::symmetry_planes`: a plane is a symmetry when its reflection of
//!    the seen points never lands in observed free space or under the support). A cell in the
//!    object's shadow is solid unless one of those planes reflects it into observed free space
//!    (a symmetric visual hull, as in Thrun & Wegbreit 2005), lies under the support plane, or
//!    lies deeper behind the seen surface than the seen part is wide. A cell hidden by a
//!    background is solid only when a plane reflects it onto that first completion.
//! 3. **Thin parts.** Parts thinner than `min_thickness` (what an opening with a ball of half
//!    that size removes) are dilated, and gaps narrower than `gap` are closed.
//! 4. **Smooth** (a Gaussian on the occupancy), extract the surface (marching tetrahedra).
//! 5. **The invented side drifts**: a smooth one-to-one warp of space, faded in with the distance
//!    from the seen surface, so the completion is plausible but not the truth; faded out again
//!    near the support, so that an object seen standing keeps standing on its base.
//! 6. **Proportions and surface noise.** A seeded scale error per axis — along the horizontal
//!    viewing direction (depth), across it, and vertically (about the support, so the object
//!    still stands where it stood) — and smooth normal displacement, whose dips under the support
//!    are flattened onto it.
//!
//! Image-to-3D models complete objects upright, on a flat base; steps 2, 5 and 6 keep that
//! (`view::symmetry_planes` admits a plane tilted from vertical only on evidence of the seen side
//! mapping onto itself; a mirror image under the support does not carve). The test
//! `objects_seen_standing_keep_their_base` holds every library object to 60 % of its base.
//!
//! The caller then normalises it to a unit box and yaws it, as before. `Severity::Mild` is the
//! earlier stand-in (the true mesh, normalised, yawed, 1.5 % ripple), kept for comparison.

pub mod compare;
pub mod grid;
pub mod tets;
pub mod view;

use std::fmt;

use crate::mesh::{TriMesh, Vec3, add, cross, dot, norm, normalize, scale, sub};
use crate::rng::SplitMix64;
use grid::Grid;
use view::{PlaneScore, Seen, View, symmetry_planes};

/// How far the stand-in strays from the truth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Severity {
    /// The earlier stand-in: the true mesh with a smooth 1.5 % ripple (no view, no completion).
    Mild,
    /// Tuned toward published single-image image-to-3D errors as far as the partial-view ICP
    /// holds its scale; milder than them on F-score (tasks/assets/README.md says where).
    Typical,
    /// About twice typical's proportion, smoothing and noise errors.
    Hard,
}

impl Severity {
    pub const ALL: [Severity; 3] = [Severity::Mild, Severity::Typical, Severity::Hard];

    pub fn parse(text: &str) -> Option<Severity> {
        match text {
            "mild" => Some(Severity::Mild),
            "typical" => Some(Severity::Typical),
            "hard" => Some(Severity::Hard),
            _ => None,
        }
    }

    /// The view-based parameters (`None` for `Mild`, which does not use the view).
    pub fn params(self) -> Option<Params> {
        match self {
            Severity::Mild => None,
            Severity::Typical => Some(Params {
                proportion_sigma: [0.12, 0.04, 0.04],
                min_thickness: 0.004,
                gap: 0.004,
                smoothing: 0.002,
                noise: 0.012,
                drift: 0.35,
            }),
            Severity::Hard => Some(Params {
                proportion_sigma: [0.20, 0.10, 0.10],
                min_thickness: 0.008,
                gap: 0.008,
                smoothing: 0.004,
                noise: 0.03,
                drift: 0.45,
            }),
        }
    }
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Severity::Mild => "mild",
            Severity::Typical => "typical",
            Severity::Hard => "hard",
        })
    }
}

/// The error model of one severity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Standard deviation of the relative scale error along the horizontal viewing direction
    /// (depth), across it (horizontal), and vertically; draws are clipped at 2.5 σ.
    pub proportion_sigma: [f64; 3],
    /// Parts thinner than this (metres) are thickened.
    pub min_thickness: f64,
    /// Gaps narrower than this (metres) are closed.
    pub gap: f64,
    /// Gaussian smoothing of the occupancy (metres, standard deviation).
    pub smoothing: f64,
    /// Peak normal displacement as a fraction of the largest extent.
    pub noise: f64,
    /// Peak displacement of the unseen side (a smooth warp of space that fades in with the
    /// distance from the seen surface), as a fraction of the largest extent.
    pub drift: f64,
}

/// Cells across the largest extent of the object.
pub const CELLS_ACROSS: f64 = 110.0;
/// No cell smaller than this (metres).
pub const MIN_CELL: f64 = 0.0012;

/// What [`from_view`] did, for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Construction {
    pub cell: f64,
    pub planes: Vec<PlaneScore>,
    /// Share of the true object's cells the view observed (took the truth).
    pub observed_share: f64,
    /// The relative scale errors drawn: depth, across, vertical.
    pub proportion_error: [f64; 3],
    /// Peak displacement of the unseen side used (fraction of the largest extent; below the
    /// severity's when the warp had to be damped to stay one-to-one).
    pub drift: f64,
    /// Solid cells of the completion on the grid's border (emptied so the surface closes).
    pub clipped_cells: usize,
}

/// The stand-in in the object frame (same frame as `reference`), with how it was made.
pub fn from_view(
    reference: &TriMesh,
    view: &View,
    params: &Params,
    seed: u64,
) -> Result<(TriMesh, Construction), String> {
    let (lo, hi) = reference.bbox();
    let extent = sub(hi, lo);
    let largest = extent[0].max(extent[1]).max(extent[2]);
    let cell = (largest / CELLS_ACROSS).max(MIN_CELL);
    // When no simplification of a surface comes out closed (rare), a slightly coarser grid
    // gives another surface.
    let mut last = None;
    for factor in [1.0, 1.07, 1.15, 1.25] {
        let (mesh, construction) = on_grid(reference, view, params, seed, cell * factor)?;
        if mesh.triangles.len() <= SIMPLIFIED_AT_MOST {
            return Ok((mesh, construction));
        }
        last = Some((mesh, construction));
    }
    last.ok_or_else(|| "no surface".to_string())
}

/// A stand-in surface with more triangles than this was not simplified.
const SIMPLIFIED_AT_MOST: usize = MAX_TRIANGLES * 103 / 100;

fn on_grid(
    reference: &TriMesh,
    view: &View,
    params: &Params,
    seed: u64,
    cell: f64,
) -> Result<(TriMesh, Construction), String> {
    let (lo, hi) = reference.bbox();
    let extent = sub(hi, lo);
    let largest = extent[0].max(extent[1]).max(extent[2]);
    let pad = params.min_thickness + params.gap + 3.0 * params.smoothing + 3.0 * cell;
    let grid = Grid::covering(lo, hi, pad, cell);
    let truth = grid.occupancy(reference);
    let classes: Vec<Seen> = (0..grid.cell_count())
        .map(|n| view.classify(grid.centre_of(n)))
        .collect();

    let seen = view.seen_points();
    if seen.len() < 16 {
        return Err("the view shows fewer than 16 pixels of the object".into());
    }
    let planes = symmetry_planes(view, &seen);
    let max_depth = seen_width(&seen, view);
    let hull = Hull::around(&seen, &planes, view, cell);

    // Step 2: the observed truth, the shadow kept unless a mirror plane carves it.
    // Only what the camera observed carves: a mirror image under the support is no evidence,
    // because a plane that is a symmetry only within the view's tolerance (tilted a few
    // degrees) sends the base's far edge under the support, and carving there rounded the
    // bases of standing objects off (a bottle stood on 15 % of its footprint).
    let reflects_into_free = |p: Vec3| {
        planes
            .iter()
            .any(|s| view.classify(s.plane.reflect(p)) == Seen::Free)
    };
    let first: Vec<bool> = (0..grid.cell_count())
        .map(|n| {
            let p = grid.centre_of(n);
            match classes[n] {
                Seen::Free | Seen::ObjectSurface => truth[n],
                Seen::Shadow => {
                    !view.is_below_support(p)
                        && view.depth_behind(p) <= max_depth
                        && hull.contains(p)
                        && !reflects_into_free(p)
                }
                Seen::Occluded | Seen::Unknown => false,
            }
        })
        .collect();
    let lookup = |p: Vec3| grid_value(&grid, &first, p);
    let completed: Vec<bool> = (0..grid.cell_count())
        .map(|n| match classes[n] {
            Seen::Occluded | Seen::Unknown => {
                let p = grid.centre_of(n);
                !view.is_below_support(p)
                    && hull.contains(p)
                    && planes.iter().any(|s| lookup(s.plane.reflect(p)))
            }
            _ => first[n],
        })
        .collect();

    // Step 3: thicken thin parts, close narrow gaps.
    let half = 0.5 * params.min_thickness;
    let opened = grid.dilate(&grid.erode(&completed, half), half);
    let thin: Vec<bool> = completed
        .iter()
        .zip(&opened)
        .map(|(&c, &o)| c && !o)
        .collect();
    let thickened = grid.dilate(&thin, 0.5 * half);
    let solid: Vec<bool> = completed
        .iter()
        .zip(&thickened)
        .map(|(&c, &t)| c || t)
        .collect();
    let closed = grid.erode(&grid.dilate(&solid, 0.5 * params.gap), 0.5 * params.gap);

    // Step 4: smooth and extract. The outermost cells are emptied so the surface closes; the
    // report counts the solid cells that reached them (a completion the view did not bound).
    let mut clipped = 0usize;
    let field: Vec<f64> = closed
        .iter()
        .enumerate()
        .map(|(n, &c)| {
            if c && on_border(&grid, n) {
                clipped += 1;
                return 0.0;
            }
            if c { 1.0 } else { 0.0 }
        })
        .collect();
    let field = grid.blur(&field, params.smoothing);
    let surface = tets::extract(&grid, &field, 0.5);
    if surface.triangles.is_empty() {
        return Err("the completed shape is empty".into());
    }

    // Step 5: the unseen side drifts (a smooth warp of space, so the surface stays closed and
    // does not cross itself), then proportions about the bounding-box centre, then the
    // surface noise.
    let mut random = SplitMix64::new(seed);
    let unseen = unseen_weight(&grid, &seen, largest);
    let mut drift_random = SplitMix64::new(seed ^ DRIFT_STREAM);
    let mut drift = Drift::new(params.drift * largest, largest, &mut drift_random);
    let support_band = SUPPORT_BAND * largest;
    let warp = |drift: &Drift, p: Vec3| {
        let weight = grid.sample(&unseen, p) * support_fade(view, p, support_band);
        add(p, scale(drift.at(p), weight))
    };
    // Keep the warp one-to-one where the surface is (Jacobian determinant ≥ 0.3).
    while drift.amplitude > 1e-3 * largest
        && surface
            .vertices
            .iter()
            .any(|&p| jacobian_determinant(|q| warp(&drift, q), p, cell) < 0.3)
    {
        drift.amplitude *= 0.7;
    }
    let drift_used = drift.amplitude / largest;
    let surface = surface.map_vertices(|p| warp(&drift, p));
    let proportion_error = params
        .proportion_sigma
        .map(|sigma| (sigma * random.gaussian()).clamp(-2.5 * sigma, 2.5 * sigma));
    let axes = proportion_axes(view);
    // About the bounding box's centre across, about the support vertically: the object still
    // stands where it stood, only taller or shorter.
    let centre = {
        let c = surface.bbox_center();
        let up = axes[2];
        let lowest = lowest_height(view, &surface);
        sub(c, scale(up, view.world_from_object.apply(c)[2] - lowest))
    };
    let stretched = surface.map_vertices(|p| {
        let d = sub(p, centre);
        let moved = axes
            .iter()
            .zip(proportion_error)
            .fold(d, |q, (axis, e)| add(q, scale(*axis, e * dot(*axis, d))));
        add(centre, moved)
    });
    let noisy = displace(&stretched, params.noise * largest, &mut random);
    // Nothing of the object below the support it was seen standing on: the noise's dips there
    // are flattened onto it.
    let floor = lowest_height(view, &stretched);
    let noisy = noisy.map_vertices(|p| onto_or_above(view, p, floor));
    let noisy = simplified(noisy, 0.25 * cell);

    let observed = truth
        .iter()
        .zip(&classes)
        .filter(|(t, c)| **t && matches!(c, Seen::Free | Seen::ObjectSurface))
        .count();
    let total = truth.iter().filter(|&&t| t).count().max(1);
    Ok((
        noisy,
        Construction {
            cell,
            planes,
            observed_share: observed as f64 / total as f64,
            proportion_error,
            drift: drift_used,
            clipped_cells: clipped,
        },
    ))
}

fn on_border(grid: &Grid, n: usize) -> bool {
    let [nx, ny, nz] = grid.dims;
    let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
    i == 0 || j == 0 || k == 0 || i + 1 == nx || j + 1 == ny || k + 1 == nz
}

/// At most about [`MAX_TRIANGLES`] triangles, by meshoptimizer's topology-preserving edge
/// collapse with a quadric error bound of `max_error` metres; the surface as extracted when
/// the simplification would leave it open. The result is closed and consistently wound, but
/// where two sheets of a thin part touch a few edges can end up on four triangles (two
/// sheets sharing the edge), which a volume, the ICP and the convex decomposition accept.
fn simplified(mesh: TriMesh, max_error: f64) -> TriMesh {
    if mesh.triangles.len() <= MAX_TRIANGLES {
        return mesh;
    }
    // Now and then a collapse leaves an edge on one or three triangles. Nearby budgets, or
    // positions moved by a few nanometres (a fixed sequence), end the collapses elsewhere.
    let mut jitter = SplitMix64::new(0x51_3D1F);
    for attempt in 0..12 {
        let target = MAX_TRIANGLES * [100, 97, 103, 94][attempt % 4] / 100;
        let moved = if attempt < 4 {
            mesh.clone()
        } else {
            TriMesh {
                vertices: mesh
                    .vertices
                    .iter()
                    .map(|v| v.map(|x| x + 1e-8 * (jitter.uniform() - 0.5)))
                    .collect(),
                triangles: mesh.triangles.clone(),
            }
        };
        if let Some(small) = simplified_to(&moved, target, max_error) {
            return small;
        }
    }
    mesh
}

fn simplified_to(mesh: &TriMesh, target: usize, max_error: f64) -> Option<TriMesh> {
    let positions: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| v.map(|x| x as f32)).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let kept = meshopt::simplify_decoder(
        &indices,
        &positions,
        3 * target,
        max_error as f32,
        meshopt::SimplifyOptions::ErrorAbsolute,
        None,
    );
    // An edge collapse can fold two sheets onto each other: triangles on the same three
    // vertices with opposite windings cancel.
    let mut balance: std::collections::HashMap<[u32; 3], i64> = std::collections::HashMap::new();
    let mut order = Vec::new();
    for corner in kept.chunks_exact(3) {
        let t = [corner[0], corner[1], corner[2]];
        let mut key = t;
        key.sort_unstable();
        let even = t == key || [t[1], t[2], t[0]] == key || [t[2], t[0], t[1]] == key;
        let entry = balance.entry(key).or_insert_with(|| {
            order.push(key);
            0
        });
        *entry += if even { 1 } else { -1 };
    }
    let mut new_index = vec![u32::MAX; mesh.vertices.len()];
    let mut out = TriMesh::default();
    for key in order {
        let t = match balance[&key].signum() {
            1 => key,
            -1 => [key[0], key[2], key[1]],
            _ => continue,
        };
        let t = t.map(|i| {
            let slot = &mut new_index[i as usize];
            if *slot == u32::MAX {
                *slot = out.vertices.len() as u32;
                out.vertices.push(mesh.vertices[i as usize]);
            }
            *slot
        });
        out.triangles.push(t);
    }
    (!out.triangles.is_empty() && crate::mesh::is_closed_cycle(&out)).then_some(out)
}

/// Triangles in a stand-in: about what image-to-3D models write (tens of thousands).
pub const MAX_TRIANGLES: usize = 20_000;

/// The convex hull of the seen surface, its reflections in the symmetry planes and the
/// projections of both onto the support: invented parts stay inside it (a shape prior: what
/// is hidden under an overhang is not filled out to the table, and the object reaches down to
/// what it stands on).
struct Hull {
    /// Outward unit normal and offset of each face: inside where n · p ≤ offset.
    faces: Vec<(Vec3, f64)>,
}

impl Hull {
    fn around(seen: &[Vec3], planes: &[PlaneScore], view: &View, tolerance: f64) -> Hull {
        let stride = (seen.len() / 3000).max(1);
        let up = normalize(view.up_in_object());
        let mut points: Vec<parry3d::math::Vector> = Vec::new();
        for &p in seen.iter().step_by(stride) {
            for q in std::iter::once(p).chain(planes.iter().map(|s| s.plane.reflect(p))) {
                let height = view.world_from_object.apply(q)[2] - view.support_z;
                let on_support = sub(q, scale(up, height.max(0.0)));
                for r in [q, on_support] {
                    points.push(parry3d::math::Vector::new(
                        r[0] as f32,
                        r[1] as f32,
                        r[2] as f32,
                    ));
                }
            }
        }
        let faces = match parry3d::transformation::try_convex_hull(&points) {
            Ok((vertices, triangles)) => triangles
                .iter()
                .filter_map(|t| {
                    let [a, b, c] = t.map(|i| {
                        let v = vertices[i as usize];
                        [v.x as f64, v.y as f64, v.z as f64]
                    });
                    let n = cross(sub(b, a), sub(c, a));
                    (norm(n) > 1e-12).then(|| {
                        let n = normalize(n);
                        (n, dot(n, a) + tolerance)
                    })
                })
                .collect(),
            // A flat or degenerate seen surface bounds nothing.
            Err(_) => Vec::new(),
        };
        Hull { faces }
    }

    fn contains(&self, p: Vec3) -> bool {
        self.faces.iter().all(|(n, offset)| dot(*n, p) <= *offset)
    }
}

/// The stand-in's occupancy at a point (false outside the grid).
fn grid_value(grid: &Grid, values: &[bool], p: Vec3) -> bool {
    grid.cell_containing(p).is_some_and(|n| values[n])
}

/// How deep behind its seen surface the unseen part may reach: the seen part's largest extent
/// across the view (objects are about as deep as they are wide), never less than 2 cm.
fn seen_width(seen: &[Vec3], view: &View) -> f64 {
    let [right, down, _] = view.camera_axes_in_object();
    let extent = |axis: Vec3| {
        let (lo, hi) = seen
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(dot(axis, p)), hi.max(dot(axis, p)))
            });
        hi - lo
    };
    extent(right).max(extent(down)).max(0.02)
}

/// Unit axes of the proportion error in the object frame: the horizontal viewing direction,
/// the horizontal direction across it, and world up.
fn proportion_axes(view: &View) -> [Vec3; 3] {
    let up = normalize(view.up_in_object());
    let [_, _, forward] = view.camera_axes_in_object();
    let horizontal = sub(forward, scale(up, dot(forward, up)));
    let depth = if norm(horizontal) > 1e-6 {
        normalize(horizontal)
    } else {
        // Looking straight down: any horizontal direction.
        normalize(cross(
            up,
            if up[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            },
        ))
    };
    let across = normalize(cross(up, depth));
    [depth, across, up]
}

/// How unseen each point is: 0 on the seen surface, rising smoothly (a smoothstep of the
/// distance to the nearest seen point) to 1 at [`UNSEEN_RAMP`] of the largest extent from it.
/// The distance is 1-Lipschitz, so the weight's gradient stays below 1.5 / ramp.
fn unseen_weight(grid: &Grid, seen: &[Vec3], largest: f64) -> Vec<f64> {
    let mut marked = vec![false; grid.cell_count()];
    for n in seen.iter().filter_map(|&p| grid.cell_containing(p)) {
        marked[n] = true;
    }
    let ramp = UNSEEN_RAMP * largest;
    grid.distance_to(&marked)
        .into_iter()
        .map(|d| {
            let t = (d / ramp).clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        })
        .collect()
}

/// The unseen side's drift fades out over this share of the largest extent above the support:
/// an object seen standing on a support keeps standing on it, on its whole base. Image-to-3D
/// models generate objects upright on a flat base; without the fade the drift tipped bases
/// under the support (a microwave's corner 6 cm under it, a can's side 13 mm) and the object
/// rested on a point.
const SUPPORT_BAND: f64 = 0.15;

/// 0 at and under the support, rising smoothly to 1 at `band` above it.
fn support_fade(view: &View, p: Vec3, band: f64) -> f64 {
    let height = view.world_from_object.apply(p)[2] - view.support_z;
    let t = (height / band).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The world height of the lowest vertex of `mesh` (object frame).
fn lowest_height(view: &View, mesh: &TriMesh) -> f64 {
    mesh.vertices
        .iter()
        .map(|&p| view.world_from_object.apply(p)[2])
        .fold(f64::INFINITY, f64::min)
}

/// `p` (object frame), moved straight up onto the world height `floor` when it lies under it.
fn onto_or_above(view: &View, p: Vec3, floor: f64) -> Vec3 {
    let below = floor - view.world_from_object.apply(p)[2];
    if below > 0.0 {
        add(p, scale(view.up_in_object(), below))
    } else {
        p
    }
}

/// The random stream of the unseen side's drift (kept apart from the proportion draws).
const DRIFT_STREAM: u64 = 0x5eed_d71f_7a11_0001;

/// det ∂f/∂p at `p` by central differences of step `h`.
fn jacobian_determinant(f: impl Fn(Vec3) -> Vec3, p: Vec3, h: f64) -> f64 {
    let column = |k: usize| {
        let mut a = p;
        let mut b = p;
        a[k] += h;
        b[k] -= h;
        scale(sub(f(a), f(b)), 0.5 / h)
    };
    let (x, y, z) = (column(0), column(1), column(2));
    dot(x, cross(y, z))
}

/// Distance from the seen surface (fraction of the largest extent) at which a point counts as
/// fully unseen.
const UNSEEN_RAMP: f64 = 0.2;

/// A smooth random displacement field of peak `amplitude`: three sinusoidal modes of random
/// displacement direction, wave direction and phase, 0.3 to 0.6 cycles across `size`. Its
/// gradient stays below 0.6 · 2π · amplitude / size; whether the weighted warp stays one-to-one
/// is checked where the surface is (its Jacobian determinant) and the amplitude cut if not.
struct Drift {
    modes: Vec<(Vec3, Vec3, f64)>,
    amplitude: f64,
}

impl Drift {
    fn new(amplitude: f64, size: f64, random: &mut SplitMix64) -> Drift {
        let modes = (0..3)
            .map(|_| {
                let direction =
                    normalize([random.gaussian(), random.gaussian(), random.gaussian()]);
                let wave = normalize([random.gaussian(), random.gaussian(), random.gaussian()]);
                let frequency = std::f64::consts::TAU * (0.3 + 0.3 * random.uniform()) / size;
                let phase = std::f64::consts::TAU * random.uniform();
                (direction, scale(wave, frequency), phase)
            })
            .collect();
        Drift { modes, amplitude }
    }

    fn at(&self, p: Vec3) -> Vec3 {
        let weight = self.amplitude / self.modes.len() as f64;
        self.modes
            .iter()
            .fold([0.0; 3], |sum, (direction, wave, phase)| {
                add(
                    sum,
                    scale(*direction, weight * (dot(*wave, p) + phase).sin()),
                )
            })
    }
}

/// Smooth normal displacement of peak `amplitude`: three low-frequency waves (about one cycle
/// across the object) and three at four times that frequency with a quarter of the weight.
fn displace(mesh: &TriMesh, amplitude: f64, random: &mut SplitMix64) -> TriMesh {
    let (lo, hi) = mesh.bbox();
    let size = norm(sub(hi, lo)).max(1e-9);
    let mut waves = Vec::new();
    for (cycles, weight) in [(1.0, 1.0), (4.0, 0.25)] {
        for _ in 0..3 {
            let direction = normalize([random.gaussian(), random.gaussian(), random.gaussian()]);
            let frequency = std::f64::consts::TAU * cycles * (0.6 + 0.6 * random.uniform()) / size;
            let phase = std::f64::consts::TAU * random.uniform();
            waves.push((direction, frequency, phase, weight));
        }
    }
    let total: f64 = waves.iter().map(|w| w.3).sum();
    let field = |p: Vec3| {
        waves
            .iter()
            .map(|(d, f, phase, w)| w * (f * dot(*d, p) + phase).sin())
            .sum::<f64>()
            * amplitude
            / total
    };
    let normals = mesh.vertex_normals();
    TriMesh {
        vertices: mesh
            .vertices
            .iter()
            .zip(&normals)
            .map(|(&v, &n)| add(v, scale(n, field(v))))
            .collect(),
        triangles: mesh.triangles.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backgrounds::shelf;
    use crate::mesh::subdivided_box;
    use crate::objects::all_objects;
    use crate::render::{Camera, INTRINSICS, SceneShape, render};
    use crate::scenes::{UP, all_scenes};
    use parry3d::math::Vector;
    use parry3d::query::PointQuery;

    fn exact(params: &Params) -> Params {
        Params {
            proportion_sigma: [0.0; 3],
            noise: 0.0,
            drift: 0.0,
            ..*params
        }
    }

    /// A synthetic object on the table (z = 0), seen from above and in front.
    fn rendered(object: &TriMesh) -> (Camera, crate::render::Render) {
        let table = SceneShape::cuboid([1.0, 1.0, 0.04], [0.5, 0.0, -0.02], [0.5; 3]);
        let shape =
            SceneShape::mesh(object, [0.8, 0.2, 0.2], true).unwrap_or_else(|e| panic!("{e}"));
        let camera = Camera::look_at([0.2, -0.1, 0.35], [0.5, 0.0, 0.03], UP);
        let image = render(&[table, shape], &camera, &INTRINSICS);
        (camera, image)
    }

    fn view_of<'a>(camera: Camera, image: &'a crate::render::Render) -> View<'a> {
        View {
            camera,
            render: image,
            world_from_object: crate::pose::RigidPose {
                translation: [0.0; 3],
                rotation: [1.0, 0.0, 0.0, 0.0],
            },
            tolerance: 0.002,
            support_z: -0.001,
        }
    }

    fn stand_in_of(scene_task: &str, severity: Severity) -> crate::StandIn {
        let objects = all_objects();
        let scenes = all_scenes(shelf());
        let scene = scenes
            .iter()
            .find(|s| s.task == scene_task)
            .unwrap_or_else(|| panic!("no scene {scene_task}"));
        let object = objects
            .iter()
            .find(|o| o.name == scene.object)
            .unwrap_or_else(|| panic!("no object"));
        crate::make_stand_in(scene, object, severity).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_stand_in_is_deterministic_and_closed() {
        let a = stand_in_of("push_up_ramp", Severity::Typical);
        let b = stand_in_of("push_up_ramp", Severity::Typical);
        assert_eq!(a.generated, b.generated);
        assert!(crate::mesh::is_closed_cycle(&a.generated));
        assert!(a.generated.signed_volume() > 0.0);
        assert!(a.generated.triangles.len() <= MAX_TRIANGLES * 103 / 100);
        let (lo, hi) = a.generated.bbox();
        let largest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        assert!(
            (largest - 1.0).abs() < 1e-9,
            "normalised to a unit box: {largest}"
        );
    }

    #[test]
    fn harder_severities_stray_further_from_the_truth() {
        let objects = all_objects();
        let Some(bowl) = objects.iter().find(|o| o.name == "bowl") else {
            panic!("no bowl");
        };
        let chamfer = |severity| {
            let s = stand_in_of("slide_bowl", severity);
            compare::compare(&s.in_object, &bowl.reference).chamfer_m
        };
        let (mild, typical, hard) = (
            chamfer(Severity::Mild),
            chamfer(Severity::Typical),
            chamfer(Severity::Hard),
        );
        assert!(
            mild <= typical && typical <= hard,
            "{mild} {typical} {hard}"
        );
    }

    #[test]
    fn the_seen_side_is_kept() {
        // Without the proportion error and the noise, the seen surface stays where it was: the
        // completion and the unseen side's drift (kept at typical's) leave it in place.
        let objects = all_objects();
        let scenes = all_scenes(shelf());
        let Some(scene) = scenes.iter().find(|s| s.task == "slide_bowl") else {
            panic!("no scene");
        };
        let Some(bowl) = objects.iter().find(|o| o.name == "bowl") else {
            panic!("no bowl");
        };
        let (camera, image) =
            crate::views::render_scene(scene, bowl).unwrap_or_else(|e| panic!("{e}"));
        let view = crate::scene_view(scene, bowl, &image, camera);
        let Some(params) = Severity::Typical.params() else {
            panic!("typical has parameters");
        };
        let drifting = Params {
            drift: params.drift,
            ..exact(&params)
        };
        let (mesh, made) =
            from_view(&bowl.reference, &view, &drifting, 1).unwrap_or_else(|e| panic!("{e}"));
        assert!(made.drift > 0.1, "drift {}", made.drift);
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| Vector::new(v[0] as f32, v[1] as f32, v[2] as f32))
            .collect();
        let surface = parry3d::shape::TriMesh::new(vertices, mesh.triangles.clone())
            .unwrap_or_else(|e| panic!("{e:?}"));
        let mut distances: Vec<f64> = view
            .seen_points()
            .iter()
            .step_by(7)
            .map(|p| {
                surface.distance_to_local_point(
                    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32),
                    false,
                ) as f64
            })
            .collect();
        distances.sort_by(f64::total_cmp);
        let median = distances[distances.len() / 2];
        let p95 = distances[distances.len() * 95 / 100];
        assert!(median < 0.0015, "median {median}");
        assert!(p95 < 0.004, "95th percentile {p95}");
    }

    /// The area (m²) of the convex hull, in world x-y, of the vertices within 3 mm of the lowest
    /// one at `world_from_object`: what the object stands on. And that lowest height.
    fn resting_footprint(mesh: &TriMesh, world_from_object: &crate::pose::RigidPose) -> (f64, f64) {
        let world: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|&p| world_from_object.apply(p))
            .collect();
        let lowest = world.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        let mut base: Vec<[f64; 2]> = world
            .iter()
            .filter(|p| p[2] < lowest + 0.003)
            .map(|p| [p[0], p[1]])
            .collect();
        base.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        // Andrew's monotone chain: the lower hull, then the upper.
        let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
        };
        let mut ring: Vec<[f64; 2]> = Vec::new();
        for pass in [base.clone(), base.iter().rev().copied().collect()] {
            let start = ring.len();
            for p in pass {
                while ring.len() >= start + 2
                    && turn(ring[ring.len() - 2], ring[ring.len() - 1], p) <= 0.0
                {
                    ring.pop();
                }
                ring.push(p);
            }
            ring.pop();
        }
        let area = (0..ring.len())
            .map(|i| {
                let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            .abs()
            / 2.0;
        (area, lowest)
    }

    #[test]
    fn objects_seen_standing_keep_their_base() {
        // Image-to-3D models generate objects upright on a flat base. The stand-in's invented
        // base once left a bottle standing on 15 % of its footprint (docs/benchmarks.md, "The
        // stand-ins' bases"); every object of the library now keeps at least 60 % of it, and
        // nothing of it lies more than 3 mm under the reference's lowest point.
        let objects = all_objects();
        for scene in all_scenes(shelf()) {
            let Some(object) = objects.iter().find(|o| o.name == scene.object) else {
                panic!("no object {}", scene.object);
            };
            let (camera, image) =
                crate::views::render_scene(&scene, object).unwrap_or_else(|e| panic!("{e}"));
            let view = crate::scene_view(&scene, object, &image, camera);
            let Some(params) = Severity::Typical.params() else {
                panic!("typical has parameters");
            };
            let seed = crate::rng::seed_from_name(object.name);
            let (mesh, _) = from_view(&object.reference, &view, &params, seed)
                .unwrap_or_else(|e| panic!("{e}"));
            let (reference, reference_low) =
                resting_footprint(&object.reference, &view.world_from_object);
            let (made, low) = resting_footprint(&mesh, &view.world_from_object);
            assert!(
                made >= 0.6 * reference,
                "{}: stands on {:.1} of {:.1} cm²",
                scene.task,
                made * 1e4,
                reference * 1e4
            );
            assert!(
                low >= reference_low - 0.003,
                "{}: {:.1} mm under the support",
                scene.task,
                (reference_low - low) * 1e3
            );
        }
    }

    /// Occupied length along +x through a point, on a fine grid.
    fn solid_run_along_x(mesh: &TriMesh, y: f64, z: f64, from: f64, to: f64) -> f64 {
        let grid = Grid::covering([from, y, z], [to, y, z], 0.0, 0.0002);
        let inside = grid.occupancy(mesh);
        let (j, k) = (grid.dims[1] / 2, grid.dims[2] / 2);
        (0..grid.dims[0])
            .filter(|&i| inside[grid.index(i, j, k)])
            .count() as f64
            * grid.cell
    }

    #[test]
    fn thin_parts_are_thickened_and_narrow_gaps_closed() {
        // A 4 cm block with a 1.5 mm thick, 4 cm tall fin 2 cm in front of it, joined at the
        // bottom: a handle-like thin part and a 2 cm gap; and a second block 2 mm behind the
        // first (a door gap).
        let block = subdivided_box([0.50, -0.02, 0.0], [0.54, 0.02, 0.04], 0.01);
        let fin = subdivided_box([0.4785, -0.02, 0.0], [0.48, 0.02, 0.04], 0.01);
        let foot = subdivided_box([0.4785, -0.02, 0.0], [0.50, 0.02, 0.005], 0.01);
        let behind = subdivided_box([0.542, -0.02, 0.0], [0.56, 0.02, 0.04], 0.01);
        let object = TriMesh::merge(&[block, fin, foot, behind]);
        let (camera, image) = rendered(&object);
        let view = view_of(camera, &image);
        let Some(params) = Severity::Typical.params() else {
            panic!("typical has parameters");
        };
        let (mesh, _) =
            from_view(&object, &view, &exact(&params), 3).unwrap_or_else(|e| panic!("{e}"));
        let fin = solid_run_along_x(&mesh, 0.0, 0.025, 0.470, 0.490);
        assert!(fin >= 0.003, "the 1.5 mm fin is {fin} m thick");
        let gap = solid_run_along_x(&mesh, 0.0, 0.025, 0.535, 0.547);
        assert!(
            gap > 0.0115,
            "the 2 mm gap is not closed: solid {gap} of 12 mm"
        );
    }
}
