//! Real2sim: a metric simulation mesh from one RGB-D view (the paper's batched ICP with scale), the
//! mesh baselines (Poisson surface, library retrieval, the reference mesh) and the convex
//! decomposition the simulator collides with. Cached by content hash in the build directory.

pub mod clean;
pub mod cloud;
pub mod decimate;
pub mod decompose;
pub mod generator;
pub mod icp;
mod kdtree;
pub mod library;
pub mod metrics;
pub mod parts;
pub mod poisson;
pub mod reach;
pub mod render;
pub mod rng;
pub mod stage;
pub mod surface;
pub mod transform;
mod umeyama;
