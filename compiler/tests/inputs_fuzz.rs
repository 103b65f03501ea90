//! Every loader returns an error, never a panic, on random bytes (some behind a valid magic),
//! and never panics on mutated valid files.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use tempfile::TempDir;
use zerobot_compiler::inputs::image::{load_depth, load_mask, load_rgb};
use zerobot_compiler::inputs::mesh::load_mesh;
use zerobot_compiler::inputs::urdf::load_urdf;

/// Deterministic xorshift64* so failures reproduce.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
}

const MAGICS: [&[u8]; 9] = [
    b"",
    b"ply\n",
    b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
    b"glTF",
    b"glTF\x02\x00\x00\x00",
    b"solid ",
    b"\x89PNG\r\n\x1a\n",
    b"v 0 0 0\nf ",
    b"<robot name=\"r\">",
];

type Loader = dyn Fn(&Path) -> bool;

/// Runs one loader on one file and returns whether it succeeded; a panic fails the test.
fn outcome(case: usize, loader: &str, load: impl FnOnce() -> bool) -> bool {
    match catch_unwind(AssertUnwindSafe(load)) {
        Ok(succeeded) => succeeded,
        Err(payload) => {
            let message = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|m| m.to_string()))
                .unwrap_or_default();
            panic!("case {case}: {loader} panicked: {message}");
        }
    }
}

/// Feeds `bytes` to every loader; returns the names of loaders that accepted it.
fn run_all_loaders(dir: &Path, case: usize, bytes: &[u8]) -> Vec<&'static str> {
    let mut accepted = Vec::new();
    for extension in ["obj", "stl", "ply", "glb", "gltf"] {
        let file = dir.join(format!("input.{extension}"));
        std::fs::write(&file, bytes).unwrap();
        if outcome(case, extension, || load_mesh(&file).is_ok()) {
            accepted.push(extension);
        }
    }
    let file = dir.join("input.bin");
    std::fs::write(&file, bytes).unwrap();
    let loaders: [(&'static str, &Loader); 4] = [
        ("load_rgb", &|p| load_rgb(p).is_ok()),
        ("load_depth", &|p| load_depth(p).is_ok()),
        ("load_mask", &|p| load_mask(p).is_ok()),
        ("load_urdf", &|p| load_urdf(p).is_ok()),
    ];
    for (name, load) in loaders {
        if outcome(case, name, || load(&file)) {
            accepted.push(name);
        }
    }
    accepted
}

#[test]
fn random_bytes_are_refused_by_every_loader_without_panics() {
    let dir = TempDir::new().unwrap();
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    for case in 0..2_000 {
        let magic = MAGICS[(rng.next() % MAGICS.len() as u64) as usize];
        let length = (rng.next() % 4096) as usize;
        let mut bytes = magic.to_vec();
        bytes.extend((0..length).map(|_| rng.next() as u8));
        let accepted = run_all_loaders(dir.path(), case, &bytes);
        assert!(accepted.is_empty(), "case {case}: accepted by {accepted:?}");
    }
}

#[test]
fn mutated_valid_files_never_panic() {
    let dir = TempDir::new().unwrap();
    let ply = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_vec();
    let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nf 1/1 2/2 3/3\n".to_vec();
    let stl = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n".to_vec();
    let png_path = dir.path().join("seed.png");
    image::RgbImage::from_fn(8, 8, |x, y| image::Rgb([x as u8, y as u8, 3]))
        .save(&png_path)
        .unwrap();
    let png = std::fs::read(&png_path).unwrap();
    let seeds = [ply, obj, stl, png];
    let mut rng = XorShift(42);
    for case in 0..500 {
        let mut bytes = seeds[case % seeds.len()].clone();
        for _ in 0..1 + rng.next() % 4 {
            let position = (rng.next() as usize) % bytes.len();
            bytes[position] = rng.next() as u8;
        }
        if rng.next().is_multiple_of(3) {
            bytes.truncate((rng.next() as usize) % bytes.len());
        }
        run_all_loaders(dir.path(), case, &bytes);
    }
}
