//! The ACDC-NN baseline's retrieval: the library mesh most like the object's partial cloud.
//!
//! ACDC retrieves the nearest mesh from a database by image features (learned embeddings of the
//! rendered candidates). This is a geometric stand-in, not a reproduction: each library mesh is
//! viewed from a set of directions, only the surface a camera would see from each is kept, and
//! that partial surface is compared with the cloud by a descriptor that ignores rotation —
//! sorted principal extents (shape proportions), a D2 shape distribution (histogram of distances
//! between random point pairs, normalised by the largest extent) and, weakly, the absolute size.
//! The caller then scales and poses the chosen mesh by ICP.

use std::path::Path;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::inputs::mesh::{MeshError, TriMesh, load_mesh};
use crate::real2sim::cloud::PointCloud;
use zerobot_plan::rng::SplitMix64;

/// One mesh of the retrieval library, named by its file stem.
#[derive(Debug, Clone, PartialEq)]
pub struct LibraryMesh {
    pub name: String,
    pub mesh: TriMesh,
}

/// Why the library could not be loaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LibraryError {
    #[error(
        "the mesh library folder {path} does not exist; build it with `python3 scripts/library_from_packages.py` (tasks/assets/library) or point the task at one"
    )]
    Missing { path: String },
    #[error("cannot list the mesh library folder {path}: {reason}")]
    Unreadable { path: String, reason: String },
    #[error("the mesh library folder {path} holds no .obj, .stl, .ply or .glb files")]
    Empty { path: String },
    #[error("library mesh {file}: {source}")]
    Mesh { file: String, source: MeshError },
}

const LIBRARY_EXTENSIONS: [&str; 4] = ["obj", "stl", "ply", "glb"];

/// Loads every .obj, .stl, .ply and .glb file in `dir` (not its subfolders), sorted by name.
pub fn load_library(dir: &Path) -> Result<Vec<LibraryMesh>, LibraryError> {
    let shown = dir.display().to_string();
    if !dir.is_dir() {
        return Err(LibraryError::Missing { path: shown });
    }
    let unreadable = |e: std::io::Error| LibraryError::Unreadable {
        path: shown.clone(),
        reason: e.to_string(),
    };
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(unreadable)? {
        let path = entry.map_err(unreadable)?.path();
        let is_mesh = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| LIBRARY_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
        if is_mesh && path.is_file() {
            files.push(path);
        }
    }
    if files.is_empty() {
        return Err(LibraryError::Empty { path: shown });
    }
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let mesh = load_mesh(&path).map_err(|source| LibraryError::Mesh {
                file: path.display().to_string(),
                source,
            })?;
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            Ok(LibraryMesh { name, mesh })
        })
        .collect()
}

/// Whether two meshes are the same object up to a move, a turn and a uniform scale: the same
/// vertex and triangle counts and the same sorted vertex distances from the centroid, relative
/// to the largest (within 1e-4). A library must not hold the task's own object: retrieval
/// would then be the oracle.
pub fn same_object(a: &TriMesh, b: &TriMesh) -> bool {
    if a.vertices.len() != b.vertices.len()
        || a.triangles.len() != b.triangles.len()
        || a.vertices.is_empty()
    {
        return false;
    }
    let profile = |mesh: &TriMesh| {
        let n = mesh.vertices.len() as f64;
        let centroid = mesh.vertices.iter().fold([0.0; 3], |c, v| {
            [c[0] + v[0] / n, c[1] + v[1] / n, c[2] + v[2] / n]
        });
        let mut distances: Vec<f64> = mesh
            .vertices
            .iter()
            .map(|v| {
                ((v[0] - centroid[0]).powi(2)
                    + (v[1] - centroid[1]).powi(2)
                    + (v[2] - centroid[2]).powi(2))
                .sqrt()
            })
            .collect();
        distances.sort_by(f64::total_cmp);
        let largest = distances.last().copied().unwrap_or(0.0).max(1e-12);
        distances.iter().map(|d| d / largest).collect::<Vec<f64>>()
    };
    profile(a)
        .iter()
        .zip(profile(b))
        .all(|(x, y)| (x - y).abs() <= 1e-4)
}

/// Library indices with their descriptor distance to the cloud, nearest first (ties by index).
///
/// Each mesh is scored by its best-matching view: its camera-facing surface seen from the
/// camera's elevation at eight azimuths, and from the 14 axis and diagonal directions for
/// objects that do not stand upright. Deterministic (fixed sampling seeds).
pub fn rank_by_similarity(
    cloud: &PointCloud,
    camera_position: [f64; 3],
    library: &[LibraryMesh],
) -> Vec<(usize, f64)> {
    let Some(cloud_descriptor) = Descriptor::of(&cloud.points) else {
        return (0..library.len()).map(|i| (i, f64::INFINITY)).collect();
    };
    let views = view_directions(&cloud.points, camera_position);
    let mut ranking: Vec<(usize, f64)> = library
        .iter()
        .enumerate()
        .map(|(index, entry)| {
            let surface = sample_surface(&entry.mesh, MESH_SAMPLES, SAMPLING_SEED);
            let distance = views
                .iter()
                .filter_map(|&view| Descriptor::of(&visible_points(&surface, view)))
                .map(|d| cloud_descriptor.distance(&d))
                .fold(f64::INFINITY, f64::min);
            (index, distance)
        })
        .collect();
    ranking.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    ranking
}

const MESH_SAMPLES: usize = 3000;
const SAMPLING_SEED: u64 = 0x5eed_acdc;
const PAIR_SEED: u64 = 0xd2d2_d2d2;
/// Point pairs drawn for the D2 histogram.
const PAIRS: usize = 4000;
const D2_BINS: usize = 16;
/// D2 covers distances up to this multiple of the largest principal extent.
const D2_RANGE: f64 = 1.25;
/// Both point sets are thinned to a voxel grid of this many cells across their bounding-box
/// diagonal, so camera sampling density (dense near, sparse at grazing angles) and area sampling
/// compare fairly.
const VOXELS_ACROSS: f64 = 40.0;
/// Weights of the descriptor terms: proportions, shape distribution, log size ratio.
const RATIO_WEIGHT: f64 = 1.0;
const D2_WEIGHT: f64 = 4.0;
const SIZE_WEIGHT: f64 = 0.1;

/// Viewing directions (unit, from the camera into the scene) to look at a library mesh from.
fn view_directions(points: &[[f64; 3]], camera_position: [f64; 3]) -> Vec<Vector3<f64>> {
    let centroid = points
        .iter()
        .fold(Vector3::zeros(), |s, p| s + Vector3::from(*p))
        / points.len().max(1) as f64;
    let to_object = centroid - Vector3::from(camera_position);
    let horizontal = (to_object.x * to_object.x + to_object.y * to_object.y).sqrt();
    let elevation = (-to_object.z).atan2(horizontal.max(1e-9));
    let mut views: Vec<Vector3<f64>> = (0..8)
        .map(|k| {
            let azimuth = std::f64::consts::TAU * k as f64 / 8.0;
            Vector3::new(
                elevation.cos() * azimuth.cos(),
                elevation.cos() * azimuth.sin(),
                -elevation.sin(),
            )
        })
        .collect();
    for x in -1i32..=1 {
        for y in -1i32..=1 {
            for z in -1i32..=1 {
                let nonzero = [x, y, z].iter().filter(|&&c| c != 0).count();
                if nonzero == 1 || nonzero == 3 {
                    views.push(Vector3::new(x as f64, y as f64, z as f64).normalize());
                }
            }
        }
    }
    views
}

/// Points on a mesh's surface with their triangle's unit normal.
struct SurfaceSample {
    point: Vector3<f64>,
    normal: Vector3<f64>,
}

/// Area-weighted random points on the mesh (fixed seed), with the outward triangle normal.
fn sample_surface(mesh: &TriMesh, count: usize, seed: u64) -> Vec<SurfaceSample> {
    let corner = |i: u32| Vector3::from(mesh.vertices.get(i as usize).copied().unwrap_or_default());
    let triangles: Vec<[Vector3<f64>; 3]> = mesh.triangles.iter().map(|t| t.map(corner)).collect();
    let mut cumulative = Vec::with_capacity(triangles.len());
    let mut total = 0.0;
    for [a, b, c] in &triangles {
        total += (b - a).cross(&(c - a)).norm() / 2.0;
        cumulative.push(total);
    }
    if total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    let mut random = SplitMix64::new(seed);
    (0..count)
        .filter_map(|_| {
            let target = random.next_f64() * total;
            let index = cumulative
                .partition_point(|&c| c < target)
                .min(triangles.len() - 1);
            let [a, b, c] = triangles[index];
            let (mut u, mut v) = (random.next_f64(), random.next_f64());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let normal = (b - a).cross(&(c - a)).try_normalize(1e-18)?;
            Some(SurfaceSample {
                point: a + (b - a) * u + (c - a) * v,
                normal,
            })
        })
        .collect()
}

/// The samples a distant camera looking along `view` sees: facing it and nearest in their cell
/// of a coarse image grid (a point z-buffer).
fn visible_points(surface: &[SurfaceSample], view: Vector3<f64>) -> Vec<[f64; 3]> {
    let helper = if view.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let right = view.cross(&helper).normalize();
    let up = view.cross(&right);
    let facing: Vec<&SurfaceSample> = surface
        .iter()
        .filter(|s| s.normal.dot(&view) < 0.0)
        .collect();
    if facing.is_empty() {
        return Vec::new();
    }
    let projected: Vec<(f64, f64, f64)> = facing
        .iter()
        .map(|s| (s.point.dot(&right), s.point.dot(&up), s.point.dot(&view)))
        .collect();
    let (mut lo_u, mut hi_u, mut lo_v, mut hi_v) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(u, v, _) in &projected {
        (lo_u, hi_u, lo_v, hi_v) = (lo_u.min(u), hi_u.max(u), lo_v.min(v), hi_v.max(v));
    }
    let pixels = 32usize;
    let pixel = ((hi_u - lo_u).max(hi_v - lo_v) / pixels as f64).max(1e-9);
    let cell_of = |u: f64, v: f64| {
        let i = (((u - lo_u) / pixel) as usize).min(pixels - 1);
        let j = (((v - lo_v) / pixel) as usize).min(pixels - 1);
        j * pixels + i
    };
    let mut nearest = vec![f64::INFINITY; pixels * pixels];
    for &(u, v, depth) in &projected {
        let cell = cell_of(u, v);
        nearest[cell] = nearest[cell].min(depth);
    }
    facing
        .iter()
        .zip(&projected)
        .filter(|(_, (u, v, depth))| *depth <= nearest[cell_of(*u, *v)] + pixel)
        .map(|(s, _)| [s.point.x, s.point.y, s.point.z])
        .collect()
}

/// The rotation-invariant summary of a point set that the ranking compares.
struct Descriptor {
    /// Principal extents, largest first (metres).
    extents: [f64; 3],
    /// Normalised D2 histogram (sums to 1).
    d2: [f64; D2_BINS],
}

impl Descriptor {
    /// `None` for fewer than a handful of points or a set with no extent.
    fn of(points: &[[f64; 3]]) -> Option<Descriptor> {
        let points = voxel_thinned(points);
        if points.len() < 8 {
            return None;
        }
        let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
        let covariance = points
            .iter()
            .map(|p| (p - centroid) * (p - centroid).transpose())
            .sum::<Matrix3<f64>>()
            / points.len() as f64;
        let eigen = SymmetricEigen::new(covariance);
        let mut extents = [0.0; 3];
        for (k, extent) in extents.iter_mut().enumerate() {
            let axis = eigen.eigenvectors.column(k);
            let (lo, hi) = points.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                let t = axis.dot(&(p - centroid));
                (lo.min(t), hi.max(t))
            });
            *extent = hi - lo;
        }
        extents.sort_by(|a, b| b.total_cmp(a));
        if extents[0].is_nan() || extents[0] <= 0.0 {
            return None;
        }
        let mut d2 = [0.0; D2_BINS];
        let mut random = SplitMix64::new(PAIR_SEED);
        let n = points.len();
        for _ in 0..PAIRS {
            let a = (random.next_f64() * n as f64) as usize % n;
            let b = (random.next_f64() * n as f64) as usize % n;
            let distance = (points[a] - points[b]).norm() / extents[0];
            let bin = ((distance / D2_RANGE * D2_BINS as f64) as usize).min(D2_BINS - 1);
            d2[bin] += 1.0 / PAIRS as f64;
        }
        Some(Descriptor { extents, d2 })
    }

    fn distance(&self, other: &Descriptor) -> f64 {
        let ratios = |d: &Descriptor| [d.extents[1] / d.extents[0], d.extents[2] / d.extents[0]];
        let (a, b) = (ratios(self), ratios(other));
        let ratio_term = (a[0] - b[0]).abs() + (a[1] - b[1]).abs();
        // Earth mover's distance between the 1-D histograms: the summed CDF difference.
        let mut cdf_gap = 0.0;
        let mut emd = 0.0;
        for k in 0..D2_BINS {
            cdf_gap += self.d2[k] - other.d2[k];
            emd += cdf_gap.abs();
        }
        let d2_term = emd / D2_BINS as f64;
        let size_term = (self.extents[0] / other.extents[0]).ln().abs();
        RATIO_WEIGHT * ratio_term + D2_WEIGHT * d2_term + SIZE_WEIGHT * size_term
    }
}

/// One point (the first, in input order) per occupied voxel of a grid sized to the set.
fn voxel_thinned(points: &[[f64; 3]]) -> Vec<Vector3<f64>> {
    let finite: Vec<Vector3<f64>> = points
        .iter()
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .map(|p| Vector3::from(*p))
        .collect();
    let Some(first) = finite.first() else {
        return Vec::new();
    };
    let (lo, hi) = finite
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    let voxel = (hi - lo).norm() / VOXELS_ACROSS;
    if voxel.is_nan() || voxel <= 0.0 {
        return finite;
    }
    let mut seen = std::collections::HashSet::new();
    finite
        .into_iter()
        .filter(|p| seen.insert(((p - lo) / voxel).map(|x| x.floor() as i64)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed mesh from a grid over (u, v) ∈ [0,1]² mapped onto a surface; `u` wraps.
    fn closed_grid(rows: usize, columns: usize, at: impl Fn(f64, f64) -> [f64; 3]) -> TriMesh {
        let mut mesh = TriMesh::default();
        // Poles at v = 0 and v = 1 are single vertices.
        mesh.vertices.push(at(0.0, 0.0));
        for r in 1..rows {
            for c in 0..columns {
                mesh.vertices
                    .push(at(c as f64 / columns as f64, r as f64 / rows as f64));
            }
        }
        mesh.vertices.push(at(0.0, 1.0));
        let ring = |r: usize, c: usize| (1 + (r - 1) * columns + c % columns) as u32;
        let top = mesh.vertices.len() as u32 - 1;
        for c in 0..columns {
            mesh.triangles.push([0, ring(1, c + 1), ring(1, c)]);
            mesh.triangles
                .push([top, ring(rows - 1, c), ring(rows - 1, c + 1)]);
            for r in 1..rows - 1 {
                mesh.triangles
                    .push([ring(r, c), ring(r, c + 1), ring(r + 1, c + 1)]);
                mesh.triangles
                    .push([ring(r, c), ring(r + 1, c + 1), ring(r + 1, c)]);
            }
        }
        mesh
    }

    /// A capped cylinder about z: bottom cap, wall, top cap along v.
    fn cylinder(radius: f64, height: f64) -> TriMesh {
        closed_grid(12, 32, |u, v| {
            let a = std::f64::consts::TAU * u;
            let (r, z) = if v < 0.25 {
                (radius * v / 0.25, -height / 2.0)
            } else if v > 0.75 {
                (radius * (1.0 - v) / 0.25, height / 2.0)
            } else {
                (radius, height * ((v - 0.25) / 0.5 - 0.5))
            };
            [r * a.cos(), r * a.sin(), z]
        })
    }

    fn sphere(radius: f64) -> TriMesh {
        closed_grid(16, 32, |u, v| {
            let (a, b) = (std::f64::consts::TAU * u, std::f64::consts::PI * v);
            [
                radius * b.sin() * a.cos(),
                radius * b.sin() * a.sin(),
                -radius * b.cos(),
            ]
        })
    }

    /// A box as a closed grid (a sphere pushed onto the box surface).
    fn cuboid(half: [f64; 3]) -> TriMesh {
        let mut mesh = sphere(1.0);
        for v in &mut mesh.vertices {
            let scale = (0..3).map(|k| v[k].abs() / half[k]).fold(0.0, f64::max);
            *v = v.map(|x| x / scale);
        }
        mesh
    }

    fn library() -> Vec<LibraryMesh> {
        vec![
            LibraryMesh {
                name: "book".into(),
                mesh: cuboid([0.11, 0.08, 0.02]),
            },
            LibraryMesh {
                name: "bottle".into(),
                mesh: cylinder(0.035, 0.22),
            },
            LibraryMesh {
                name: "ball".into(),
                mesh: sphere(0.06),
            },
        ]
    }

    /// The camera-facing part of a mesh placed in the world, as the cloud a camera at
    /// `camera` would give (dense area samples, z-buffered).
    fn partial_cloud(mesh: &TriMesh, offset: [f64; 3], camera: [f64; 3]) -> PointCloud {
        let placed = TriMesh {
            vertices: mesh
                .vertices
                .iter()
                .map(|v| std::array::from_fn(|k| v[k] + offset[k]))
                .collect(),
            triangles: mesh.triangles.clone(),
        };
        let surface = sample_surface(&placed, 20000, 7);
        let view = (Vector3::from(offset) - Vector3::from(camera)).normalize();
        let points = visible_points(&surface, view);
        let normals = points.iter().map(|_| [0.0, 0.0, 1.0]).collect();
        PointCloud { points, normals }
    }

    const CAMERA: [f64; 3] = [0.0, -0.6, 0.5];

    #[test]
    fn a_tall_cylinder_ranks_the_bottle_above_the_book() {
        let cloud = partial_cloud(&cylinder(0.03, 0.15), [0.05, 0.1, 0.075], CAMERA);
        let ranking = rank_by_similarity(&cloud, CAMERA, &library());
        let position = |name: &str| ranking.iter().position(|&(i, _)| library()[i].name == name);
        assert!(position("bottle") < position("book"), "{ranking:?}");
    }

    #[test]
    fn a_flat_box_ranks_the_book_above_the_ball() {
        let cloud = partial_cloud(&cuboid([0.09, 0.07, 0.015]), [0.0, 0.05, 0.015], CAMERA);
        let ranking = rank_by_similarity(&cloud, CAMERA, &library());
        let position = |name: &str| ranking.iter().position(|&(i, _)| library()[i].name == name);
        assert!(position("book") < position("ball"), "{ranking:?}");
        assert_eq!(ranking[0].0, 0, "{ranking:?}");
    }

    #[test]
    fn the_ranking_is_deterministic_and_sorted() {
        let cloud = partial_cloud(&sphere(0.05), [0.0, 0.0, 0.05], CAMERA);
        let first = rank_by_similarity(&cloud, CAMERA, &library());
        assert_eq!(first, rank_by_similarity(&cloud, CAMERA, &library()));
        assert!(first.windows(2).all(|w| w[0].1 <= w[1].1));
        assert_eq!(first.len(), 3);
    }

    #[test]
    fn the_tasks_own_object_is_recognised_moved_turned_and_scaled() {
        let bottle = cylinder(0.03, 0.15);
        // Turned 90° about x, scaled 2.5× and moved: still the same object.
        let copy = TriMesh {
            vertices: bottle
                .vertices
                .iter()
                .map(|v| [2.5 * v[0] + 1.0, -2.5 * v[2] - 0.3, 2.5 * v[1] + 0.2])
                .collect(),
            triangles: bottle.triangles.clone(),
        };
        assert!(same_object(&bottle, &copy));
        // Another cylinder of the same tessellation but other proportions is another object.
        assert!(!same_object(&bottle, &cylinder(0.03, 0.10)));
        assert!(!same_object(&bottle, &sphere(0.05)));
        assert!(!same_object(&TriMesh::default(), &TriMesh::default()));
    }

    #[test]
    fn an_empty_cloud_ranks_everything_infinitely_far() {
        let ranking = rank_by_similarity(&PointCloud::default(), CAMERA, &library());
        assert!(ranking.iter().all(|&(_, d)| d == f64::INFINITY));
    }

    #[test]
    fn loading_sorts_by_name_and_names_bad_files() {
        let folder = tempfile::tempdir().unwrap();
        let triangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        std::fs::write(folder.path().join("b_wedge.obj"), triangle).unwrap();
        std::fs::write(folder.path().join("a_wedge.OBJ"), triangle).unwrap();
        std::fs::write(folder.path().join("notes.txt"), "not a mesh").unwrap();
        let library = load_library(folder.path()).unwrap();
        let names: Vec<&str> = library.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["a_wedge", "b_wedge"]);

        std::fs::write(folder.path().join("c_broken.stl"), "garbage").unwrap();
        let error = load_library(folder.path()).unwrap_err();
        assert!(error.to_string().contains("c_broken.stl"), "{error}");
    }

    #[test]
    fn a_missing_or_empty_folder_is_an_error() {
        let folder = tempfile::tempdir().unwrap();
        assert!(matches!(
            load_library(folder.path()),
            Err(LibraryError::Empty { .. })
        ));
        assert!(matches!(
            load_library(&folder.path().join("nowhere")),
            Err(LibraryError::Missing { .. })
        ));
    }

    #[test]
    fn the_default_library_ranks_sensibly() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/assets/library");
        let library = load_library(&root).expect("the committed library loads");
        let cloud = partial_cloud(&cylinder(0.033, 0.122), [0.0, 0.1, 0.061], CAMERA);
        let ranking = rank_by_similarity(&cloud, CAMERA, &library);
        let best = &library[ranking[0].0].name;
        println!("can-like cloud -> {best}: {:?}", &ranking[..3]);
        assert!(
            [
                "can", "bottle", "cylinder", "tumbler", "cup", "glass", "jar", "mug"
            ]
            .iter()
            .any(|word| best.contains(word)),
            "{best}"
        );
    }

    #[test]
    fn the_committed_library_is_third_party_and_holds_no_task_object() {
        let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/assets");
        let library = load_library(&assets.join("library")).expect("the committed library loads");
        assert!(library.len() >= 30, "{} meshes", library.len());
        let readme = std::fs::read_to_string(assets.join("library/README.md")).expect("README");
        for entry in &library {
            assert!(
                readme.contains(&format!("`{}.obj`", entry.name)),
                "{} not listed",
                entry.name
            );
        }
        for licence in ["robosuite.txt", "pybullet.txt"] {
            assert!(
                assets.join("library/LICENSES").join(licence).is_file(),
                "{licence}"
            );
        }
        let mut objects = 0;
        for folder in std::fs::read_dir(assets.join("objects")).expect("objects") {
            let folder = folder.expect("entry").path();
            for file in ["reference.obj", "generated.obj"] {
                let Ok(mesh) = load_mesh(&folder.join(file)) else {
                    continue;
                };
                objects += 1;
                for entry in &library {
                    assert!(
                        !same_object(&mesh, &entry.mesh),
                        "{} is the task object {}",
                        entry.name,
                        folder.display()
                    );
                }
            }
        }
        assert!(objects >= 12, "{objects} task meshes checked");
    }
}
