use std::time::Instant;
use zerobot_compiler::inputs::image::{load_depth, load_mask};
use zerobot_compiler::real2sim::*;
fn main() {
    let compiled = zerobot_compiler::compile_file(std::path::Path::new("tasks/slide_bowl.yaml"), &Default::default()).unwrap();
    let view = compiled.plan.variants[0].sim.view.clone().unwrap();
    let depth = load_depth(std::path::Path::new(&format!("tasks/{}", view.depth))).unwrap();
    let mask = load_mask(std::path::Path::new(&format!("tasks/{}", view.mask))).unwrap();
    let cloud = cloud::back_project(&depth, &mask, &view.intrinsics, view.depth_scale, &view.world_from_camera).unwrap();
    for (d, g, v) in [(4usize, 32usize, 0.006f64), (5, 24, 0.01)] {
        let o = poisson::PoissonOptions { max_depth: d, density_estimation_depth: d.min(5), grid_resolution: g, voxel_size: v, ..Default::default() };
        let s = Instant::now();
        let m = poisson::poisson_mesh(&cloud, &o);
        let q = m.as_ref().map(|m| (m.triangles.len(), metrics::fit_quality(m, &cloud, 0.01)));
        eprintln!("depth {d} grid {g} voxel {v}: {:?} {:?}", s.elapsed(), q.map_err(|e| e.to_string()));
    }
}
