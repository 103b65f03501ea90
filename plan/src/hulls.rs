//! The convex hull file: the compiler writes the convex decomposition of each mesh into it, the
//! runtime collides with what it reads back.
//!
//! Plain text, one block per hull; numbers are Rust's shortest decimal that reads back to the
//! same `f64`, so bytes are deterministic and a write–read round trip is exact:
//!
//! ```text
//! zerobot-convex-hulls 1
//! hulls <hull count>
//! hull <vertex count> <triangle count>
//! v <x> <y> <z>        (vertex count lines)
//! f <i> <j> <k>        (triangle count lines, 0-based into this hull's vertices)
//! ```
//!
//! Coordinates are in the mesh's frame and units; triangles are 0-based and wound outwards.

use std::fs;
use std::io;
use std::path::Path;

const FORMAT: &str = "zerobot-convex-hulls";
const VERSION: u32 = 1;

/// A convex polyhedron: its vertices and outward-wound triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexHull {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why a hull file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HullFileError {
    #[error("cannot read the convex hull file {path}: {reason}")]
    Read { path: String, reason: String },
    #[error(
        "the convex hull file {path} is not a valid zerobot hull file: {reason}; delete it to rebuild"
    )]
    Format { path: String, reason: String },
}

/// Writes the hulls atomically (a temp file beside `path`, then a rename).
pub fn write_hulls(path: &Path, hulls: &[ConvexHull]) -> io::Result<()> {
    let mut text = format!("{FORMAT} {VERSION}\nhulls {}\n", hulls.len());
    for hull in hulls {
        text.push_str(&format!(
            "hull {} {}\n",
            hull.vertices.len(),
            hull.triangles.len()
        ));
        for [x, y, z] in &hull.vertices {
            text.push_str(&format!("v {x:?} {y:?} {z:?}\n"));
        }
        for [a, b, c] in &hull.triangles {
            text.push_str(&format!("f {a} {b} {c}\n"));
        }
    }
    crate::files::write_atomic(path, text.as_bytes())
}

/// Reads hulls written by [`write_hulls`], checking the header, the counts, the numbers and the
/// indices.
pub fn read_hulls(path: &Path) -> Result<Vec<ConvexHull>, HullFileError> {
    let shown = path.display().to_string();
    let text = fs::read_to_string(path).map_err(|e| HullFileError::Read {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    parse_hulls(&text).map_err(|reason| HullFileError::Format {
        path: shown,
        reason,
    })
}

fn parse_hulls(text: &str) -> Result<Vec<ConvexHull>, String> {
    let mut lines = text.lines().enumerate();
    let mut next = |expected: &str| -> Result<(usize, Vec<&str>), String> {
        let (number, line) = lines
            .next()
            .ok_or_else(|| format!("the file ends where a `{expected}` line was expected"))?;
        let fields: Vec<&str> = line.split(' ').collect();
        if fields.first() != Some(&expected) {
            return Err(format!("line {}: expected a `{expected}` line", number + 1));
        }
        Ok((number + 1, fields))
    };
    let (_, header) = next(FORMAT)?;
    if header != [FORMAT, &VERSION.to_string()] {
        return Err(format!(
            "unsupported version (expected `{FORMAT} {VERSION}`)"
        ));
    }
    let count = |line: usize, field: Option<&&str>| -> Result<usize, String> {
        field
            .and_then(|f| f.parse().ok())
            .ok_or_else(|| format!("line {line}: expected a count"))
    };
    let (line, fields) = next("hulls")?;
    let hull_count = count(line, fields.get(1))?;
    let mut hulls = Vec::new();
    for _ in 0..hull_count {
        let (line, fields) = next("hull")?;
        let (vertex_count, triangle_count) =
            (count(line, fields.get(1))?, count(line, fields.get(2))?);
        let mut hull = ConvexHull {
            vertices: Vec::new(),
            triangles: Vec::new(),
        };
        for _ in 0..vertex_count {
            let (line, fields) = next("v")?;
            let vertex: Option<Vec<f64>> = fields[1..].iter().map(|f| f.parse().ok()).collect();
            match vertex.as_deref() {
                Some(&[x, y, z]) if [x, y, z].iter().all(|c| c.is_finite()) => {
                    hull.vertices.push([x, y, z])
                }
                _ => return Err(format!("line {line}: expected three finite coordinates")),
            }
        }
        for _ in 0..triangle_count {
            let (line, fields) = next("f")?;
            let triangle: Option<Vec<u32>> = fields[1..].iter().map(|f| f.parse().ok()).collect();
            match triangle.as_deref() {
                Some(&[a, b, c]) if [a, b, c].iter().all(|&i| (i as usize) < vertex_count) => {
                    hull.triangles.push([a, b, c])
                }
                _ => {
                    return Err(format!(
                        "line {line}: expected three vertex indices below {vertex_count}"
                    ));
                }
            }
        }
        hulls.push(hull);
    }
    if let Some((number, _)) = lines.find(|(_, l)| !l.is_empty()) {
        return Err(format!(
            "line {}: unexpected text after the last hull",
            number + 1
        ));
    }
    Ok(hulls)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_foreign_file_is_a_format_error_naming_the_file() {
        let folder = tempfile::tempdir().unwrap();
        let path = folder.path().join("hulls.txt");
        fs::write(&path, "something-else 1\nhulls 0\n").unwrap();
        let error = read_hulls(&path).unwrap_err();
        assert!(matches!(error, HullFileError::Format { .. }));
        assert!(error.to_string().contains("hulls.txt"), "{error}");
        fs::write(
            &path,
            "zerobot-convex-hulls 1\nhulls 1\nhull 1 1\nv 0 0 0\nf 0 0 1\n",
        )
        .unwrap();
        assert!(matches!(
            read_hulls(&path),
            Err(HullFileError::Format { .. })
        ));
    }
}
