//! The user's image-to-3D generator (the paper uses InstantMesh): an external program that takes
//! the view's RGB image and mask and writes a mesh. zerobot cannot run the network itself, so it
//! is a user setting, never part of a task file:
//!
//! - the environment variable `ZEROBOT_IMAGE_TO_3D` naming the program, or
//! - the `image_to_3d` entry of the zerobot config file (`$ZEROBOT_CONFIG`, else
//!   `$XDG_CONFIG_HOME/zerobot/config.json`, else `~/.config/zerobot/config.json`):
//!   `{"image_to_3d": {"program": "...", "args": [...], "format": "obj", "timeout_s": 600}}`.
//!
//! The program is run as `PROGRAM ARGS... RGB_PATH MASK_PATH OUTPUT_PATH` (absolute paths; the
//! output's extension is the format), must exit 0 and leave a mesh at `OUTPUT_PATH`. Its result is
//! cached in the build directory by the hash of the program (its path, plus the file's size and
//! modification time when the path names a file; a bare name on `PATH` by name only), its arguments, the format and the two images, so a recompile does not run it again.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

/// The environment variable that names the generator program.
pub const ENV_VAR: &str = "ZEROBOT_IMAGE_TO_3D";
/// The environment variable that names the config file.
pub const CONFIG_ENV_VAR: &str = "ZEROBOT_CONFIG";
/// Seconds a generator may run unless the config says otherwise.
pub const DEFAULT_TIMEOUT_S: f64 = 600.0;
/// Lines of the program's standard error quoted when it fails.
const STDERR_LINES: usize = 12;

/// How to run the generator.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneratorSetting {
    /// The program: a path (relative paths are relative to the config file's directory) or a
    /// name looked up on `PATH`.
    pub program: PathBuf,
    /// Arguments put before the three paths.
    #[serde(default)]
    pub args: Vec<String>,
    /// The mesh format the program writes: `obj`, `glb`, `ply` or `stl`.
    #[serde(default = "default_format")]
    pub format: String,
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
}

fn default_format() -> String {
    "obj".to_owned()
}

fn default_timeout() -> f64 {
    DEFAULT_TIMEOUT_S
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    image_to_3d: Option<GeneratorSetting>,
}

/// Where a setting was found, for messages.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundSetting {
    pub setting: GeneratorSetting,
    pub origin: String,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeneratorError {
    #[error(
        "no image-to-3D generator is set (looked at the environment variable {ENV_VAR} and {config})"
    )]
    NotSet { config: String },
    #[error("the zerobot config file {path}: {reason}")]
    Config { path: String, reason: String },
    #[error("the generator `{program}` (from {origin}) could not be started: {reason}")]
    Spawn {
        program: String,
        origin: String,
        reason: String,
    },
    #[error("the generator `{program}` failed ({status}){stderr}")]
    Failed {
        program: String,
        status: String,
        stderr: String,
    },
    #[error("the generator `{program}` ran longer than {seconds} s and was stopped")]
    TimedOut { program: String, seconds: f64 },
    #[error("the generator `{program}` exited 0 but wrote no mesh at {path}")]
    NoOutput { program: String, path: String },
    #[error("{0}")]
    Io(String),
}

/// The config file zerobot reads, whether or not it exists.
pub fn config_path() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os(CONFIG_ENV_VAR).filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(path));
    }
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("zerobot").join("config.json"))
}

/// The generator setting: the environment variable first, then the config file.
pub fn find_setting() -> Result<FoundSetting, GeneratorError> {
    if let Some(program) = std::env::var_os(ENV_VAR).filter(|p| !p.is_empty()) {
        return Ok(FoundSetting {
            setting: GeneratorSetting {
                program: PathBuf::from(program),
                args: Vec::new(),
                format: default_format(),
                timeout_s: DEFAULT_TIMEOUT_S,
            },
            origin: format!("the environment variable {ENV_VAR}"),
        });
    }
    let path = config_path();
    let shown = path
        .as_ref()
        .map_or("no config file (HOME is not set)".to_owned(), |p| {
            format!("the config file {}", p.display())
        });
    let not_set = || GeneratorError::NotSet {
        config: shown.clone(),
    };
    let Some(path) = path else {
        return Err(not_set());
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(not_set()),
        Err(e) => {
            return Err(GeneratorError::Config {
                path: path.display().to_string(),
                reason: e.to_string(),
            });
        }
    };
    let config: ConfigFile = serde_json::from_str(&text).map_err(|e| GeneratorError::Config {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    let Some(mut setting) = config.image_to_3d else {
        return Err(not_set());
    };
    if !["obj", "glb", "ply", "stl"].contains(&setting.format.as_str()) {
        return Err(GeneratorError::Config {
            path: path.display().to_string(),
            reason: format!(
                "image_to_3d.format `{}` is not one of obj, glb, ply, stl",
                setting.format
            ),
        });
    }
    if !(setting.timeout_s > 0.0 && setting.timeout_s.is_finite()) {
        return Err(GeneratorError::Config {
            path: path.display().to_string(),
            reason: "image_to_3d.timeout_s must be a positive number of seconds".to_owned(),
        });
    }
    // A relative program path with a directory part is relative to the config file.
    if setting.program.is_relative()
        && setting.program.components().count() > 1
        && let Some(dir) = path.parent()
    {
        setting.program = dir.join(&setting.program);
    }
    Ok(FoundSetting {
        setting,
        origin: format!("the config file {}", path.display()),
    })
}

/// The cache key of a generation: the program's identity, its arguments, the format and the
/// bytes of both images.
fn cache_key(setting: &GeneratorSetting, rgb: &[u8], mask: &[u8]) -> String {
    let mut hasher = blake3::Hasher::new();
    hasher.update(b"zerobot image_to_3d v1\n");
    hasher.update(setting.program.to_string_lossy().as_bytes());
    if let Ok(meta) = std::fs::metadata(&setting.program) {
        let modified = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos());
        hasher.update(format!("\n{} {modified}\n", meta.len()).as_bytes());
    }
    for arg in &setting.args {
        hasher.update(arg.as_bytes());
        hasher.update(b"\0");
    }
    hasher.update(setting.format.as_bytes());
    hasher.update(blake3::hash(rgb).as_bytes());
    hasher.update(blake3::hash(mask).as_bytes());
    hasher.finalize().to_hex().to_string()
}

/// What [`generate`] produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// The mesh, in the build directory.
    pub mesh: PathBuf,
    /// Whether it came from the cache (the program did not run).
    pub cached: bool,
    pub seconds: f64,
}

/// Runs the generator on `rgb` and `mask` (or takes its cached result) into
/// `out_dir/real2sim/image_to_3d/`.
pub fn generate(
    found: &FoundSetting,
    rgb: &Path,
    mask: &Path,
    out_dir: &Path,
) -> Result<Generated, GeneratorError> {
    let started = Instant::now();
    let setting = &found.setting;
    let io = |what: &str, path: &Path, e: std::io::Error| {
        GeneratorError::Io(format!("{what} {}: {e}", path.display()))
    };
    let rgb_bytes = std::fs::read(rgb).map_err(|e| io("cannot read", rgb, e))?;
    let mask_bytes = std::fs::read(mask).map_err(|e| io("cannot read", mask, e))?;
    let key = cache_key(setting, &rgb_bytes, &mask_bytes);
    let dir = out_dir
        .join("real2sim")
        .join("image_to_3d")
        .join(&key[..16]);
    let mesh = dir.join(format!("mesh.{}", setting.format));
    let marker = dir.join("key.txt");
    if std::fs::read_to_string(&marker).is_ok_and(|k| k.trim() == key) && mesh.is_file() {
        return Ok(Generated {
            mesh,
            cached: true,
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    std::fs::create_dir_all(&dir).map_err(|e| io("cannot create", &dir, e))?;
    let partial = dir.join(format!("partial-{}.{}", std::process::id(), setting.format));
    let _ = std::fs::remove_file(&partial);
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let program = setting.program.display().to_string();
    let mut child = Command::new(&setting.program)
        .args(&setting.args)
        .arg(absolute(rgb))
        .arg(absolute(mask))
        .arg(absolute(&partial))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| GeneratorError::Spawn {
            program: program.clone(),
            origin: found.origin.clone(),
            reason: e.to_string(),
        })?;
    // Read stderr on a thread: a chatty program must not block on a full pipe.
    let stderr = child.stderr.take().map(|mut pipe| {
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = pipe.read_to_string(&mut text);
            text
        })
    });
    let deadline = Duration::from_secs_f64(setting.timeout_s);
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if started.elapsed() > deadline => {
                let _ = child.kill();
                let _ = child.wait();
                let _ = std::fs::remove_file(&partial);
                return Err(GeneratorError::TimedOut {
                    program,
                    seconds: setting.timeout_s,
                });
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Err(GeneratorError::Io(format!("waiting for {program}: {e}"))),
        }
    };
    let stderr_text = stderr
        .and_then(|handle| handle.join().ok())
        .unwrap_or_default();
    if !status.success() {
        let _ = std::fs::remove_file(&partial);
        let lines: Vec<&str> = stderr_text.lines().collect();
        let tail = lines[lines.len().saturating_sub(STDERR_LINES)..].join("\n  ");
        return Err(GeneratorError::Failed {
            program,
            status: status.to_string(),
            stderr: if tail.trim().is_empty() {
                String::new()
            } else {
                format!("; its standard error ends with:\n  {tail}")
            },
        });
    }
    if std::fs::metadata(&partial).map_or(true, |m| m.len() == 0) {
        let _ = std::fs::remove_file(&partial);
        return Err(GeneratorError::NoOutput {
            program,
            path: partial.display().to_string(),
        });
    }
    std::fs::rename(&partial, &mesh).map_err(|e| io("cannot move the mesh to", &mesh, e))?;
    std::fs::write(&marker, format!("{key}\n")).map_err(|e| io("cannot write", &marker, e))?;
    Ok(Generated {
        mesh,
        cached: false,
        seconds: started.elapsed().as_secs_f64(),
    })
}
