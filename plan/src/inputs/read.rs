//! Bounded file reading and the panic guard shared by the loaders.

use std::any::Any;
use std::fs::File;
use std::io::{ErrorKind, Read};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// Input files larger than this (256 MiB) are refused before they are read.
pub const MAX_INPUT_BYTES: u64 = 256 * 1024 * 1024;

/// Why a file could not be read into memory.
#[derive(Debug)]
pub enum ReadFailure {
    Io { reason: String },
    TooLarge { bytes: u64, limit: u64 },
}

/// Reads the whole file, refusing it when it is larger than [`MAX_INPUT_BYTES`].
pub fn read_bounded(path: &Path) -> Result<Vec<u8>, ReadFailure> {
    let file = File::open(path).map_err(|error| ReadFailure::Io {
        reason: describe_io_error(&error),
    })?;
    let metadata = file.metadata().map_err(|error| ReadFailure::Io {
        reason: describe_io_error(&error),
    })?;
    if metadata.is_dir() {
        return Err(ReadFailure::Io {
            reason: "it is a directory, not a file".to_string(),
        });
    }
    if metadata.len() > MAX_INPUT_BYTES {
        return Err(ReadFailure::TooLarge {
            bytes: metadata.len(),
            limit: MAX_INPUT_BYTES,
        });
    }
    let capacity = usize::try_from(metadata.len()).unwrap_or(0);
    let mut bytes = Vec::with_capacity(capacity);
    // The file may grow between the size check and the read: never read past the limit.
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|error| ReadFailure::Io {
            reason: describe_io_error(&error),
        })?;
    let bytes_read = bytes.len() as u64;
    if bytes_read > MAX_INPUT_BYTES {
        return Err(ReadFailure::TooLarge {
            bytes: bytes_read,
            limit: MAX_INPUT_BYTES,
        });
    }
    Ok(bytes)
}

/// A short reason that tells a missing file from an unreadable one.
pub fn describe_io_error(error: &std::io::Error) -> String {
    match error.kind() {
        ErrorKind::NotFound => "file not found".to_string(),
        ErrorKind::PermissionDenied => "permission denied".to_string(),
        ErrorKind::IsADirectory => "it is a directory, not a file".to_string(),
        _ => format!("read failed ({error})"),
    }
}

/// Runs a third-party decoder, turning a panic into `Err(reason)`.
///
/// Last-resort guard: the decoders should return errors, but hostile bytes have made
/// such crates index out of bounds before.
pub fn guard_panics<T>(decode: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(decode))
        .map_err(|payload| format!("the decoder crashed ({})", panic_message(payload.as_ref())))
}

fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(message) = payload.downcast_ref::<&str>() {
        (*message).to_string()
    } else if let Some(message) = payload.downcast_ref::<String>() {
        message.clone()
    } else {
        "no message".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decoder_panic_becomes_a_reason() {
        let result: Result<(), String> = guard_panics(|| panic!("index 7 out of range"));
        assert_eq!(
            result,
            Err("the decoder crashed (index 7 out of range)".to_string())
        );
    }
}
