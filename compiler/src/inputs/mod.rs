//! Decoding and checking the files a task file names: RGB/depth/mask images here; meshes and
//! URDFs, which the runtime reads too, in the plan crate ([`zerobot_plan::inputs`]).
//!
//! Every loader returns a typed error whose `Display` is a one-line message a user can act on;
//! the compiler turns those into located diagnostics. No loader panics on any input: files are
//! size-checked before they are read, and third-party decoders run behind a panic guard.

pub mod image;
pub use zerobot_plan::inputs::{mesh, read, urdf};

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

pub use zerobot_plan::inputs::MAX_INPUT_BYTES;

/// BLAKE3 hash of the file's bytes as lowercase hex (64 characters), read in a stream.
///
/// This is the cache key for real2sim assets built from the file.
pub fn content_hash(path: &Path) -> Result<String, std::io::Error> {
    let file = File::open(path)?;
    let mut hasher = blake3::Hasher::new();
    hasher.update_reader(BufReader::new(file))?;
    Ok(hasher.finalize().to_hex().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_hash_is_blake3_hex_of_the_bytes() {
        let dir = tempfile::TempDir::new().unwrap();
        let path = dir.path().join("a.bin");
        std::fs::write(&path, b"abc").unwrap();
        assert_eq!(
            content_hash(&path).unwrap(),
            "6437b3ac38465133ffb63b75273a8db548c558465d79db03fd359c6cd5bd9d85"
        );
    }

    #[test]
    fn content_hash_of_missing_file_is_not_found() {
        let dir = tempfile::TempDir::new().unwrap();
        let error = content_hash(&dir.path().join("missing")).unwrap_err();
        assert_eq!(error.kind(), std::io::ErrorKind::NotFound);
    }
}
