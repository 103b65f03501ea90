//! Decoding and checking the files a plan (and the task file before it) names: meshes and URDFs.
//!
//! Every loader returns a typed error whose `Display` is a one-line message a user can act on;
//! the compiler turns those into located diagnostics. No loader panics on any input: files are
//! size-checked before they are read ([`read::read_bounded`]), and third-party decoders run
//! behind a panic guard ([`read::guard_panics`]).

pub mod mesh;
pub mod read;
pub mod urdf;

pub use read::MAX_INPUT_BYTES;
