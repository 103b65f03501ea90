//! Mesh loading: a unit cube in every format, and each error variant from a crafted file.

use std::path::PathBuf;

use tempfile::TempDir;
use zerobot_compiler::inputs::mesh::{
    MAX_TRIANGLES, MeshError, MeshFormat, TriMesh, load_mesh, mesh_format, mesh_stats,
};

const CUBE_VERTICES: [[f32; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];
/// Outward-facing quads of the unit cube, as indices into `CUBE_VERTICES`.
const CUBE_QUADS: [[u16; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [2, 3, 7, 6],
    [1, 2, 6, 5],
    [3, 0, 4, 7],
];

fn cube_triangles() -> Vec<[u16; 3]> {
    CUBE_QUADS
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect()
}

fn write(dir: &TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn assert_unit_cube(mesh: &TriMesh, vertices: usize) {
    let stats = mesh_stats(mesh);
    assert_eq!(stats.triangles, 12);
    assert_eq!(stats.vertices, vertices);
    assert_eq!(stats.degenerate_triangles, 0);
    assert_eq!(stats.bbox_min, [0.0, 0.0, 0.0]);
    assert_eq!(stats.bbox_max, [1.0, 1.0, 1.0]);
}

fn cube_obj() -> String {
    let mut text = String::from("# unit cube\no cube\n");
    for v in CUBE_VERTICES {
        text += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for q in CUBE_QUADS {
        text += &format!("f {} {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1);
    }
    text
}

fn ascii_stl(triangles: &[[[f32; 3]; 3]]) -> String {
    let mut text = String::from("solid cube\n");
    for triangle in triangles {
        text += "facet normal 0 0 0\nouter loop\n";
        for v in triangle {
            text += &format!("vertex {} {} {}\n", v[0], v[1], v[2]);
        }
        text += "endloop\nendfacet\n";
    }
    text + "endsolid cube\n"
}

fn binary_stl(header: &[u8], triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut bytes = vec![0u8; 80];
    bytes[..header.len()].copy_from_slice(header);
    bytes.extend((triangles.len() as u32).to_le_bytes());
    for triangle in triangles {
        bytes.extend([0u8; 12]);
        for v in triangle {
            for c in v {
                bytes.extend(c.to_le_bytes());
            }
        }
        bytes.extend([0u8; 2]);
    }
    bytes
}

fn cube_corner_triangles() -> Vec<[[f32; 3]; 3]> {
    cube_triangles()
        .iter()
        .map(|t| t.map(|i| CUBE_VERTICES[i as usize]))
        .collect()
}

fn ascii_ply(vertices: &[[f32; 3]], faces: &[Vec<i64>]) -> String {
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        vertices.len()
    );
    if !faces.is_empty() {
        text += &format!(
            "element face {}\nproperty list uchar int vertex_indices\n",
            faces.len()
        );
    }
    text += "end_header\n";
    for v in vertices {
        text += &format!("{} {} {}\n", v[0], v[1], v[2]);
    }
    for face in faces {
        let indices: Vec<String> = face.iter().map(i64::to_string).collect();
        text += &format!("{} {}\n", face.len(), indices.join(" "));
    }
    text
}

fn binary_ply_with_doubles(vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment doubles and uint lists\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nelement face {}\nproperty list uchar uint vertex_index\nend_header\n",
        vertices.len(),
        faces.len()
    );
    let mut bytes = header.into_bytes();
    for v in vertices {
        for c in v {
            bytes.extend(c.to_le_bytes());
        }
        bytes.push(200);
    }
    for face in faces {
        bytes.push(3);
        for i in face {
            bytes.extend(i.to_le_bytes());
        }
    }
    bytes
}

/// Binary glTF with one mesh (u16 indices) under one node translated by `translation`.
fn glb(positions: &[[f32; 3]], indices: &[u16], translation: [f32; 3]) -> Vec<u8> {
    let mut bin = Vec::new();
    for p in positions {
        for c in p {
            bin.extend(c.to_le_bytes());
        }
    }
    let positions_len = bin.len();
    for i in indices {
        bin.extend(i.to_le_bytes());
    }
    let indices_len = bin.len() - positions_len;
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"mesh":0,"translation":[{},{},{}]}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
        "buffers":[{{"byteLength":{}}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{positions_len}}},
                       {{"buffer":0,"byteOffset":{positions_len},"byteLength":{indices_len}}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":[0,0,0],"max":[1,1,1]}},
                     {{"bufferView":1,"componentType":5123,"count":{},"type":"SCALAR"}}]}}"#,
        translation[0],
        translation[1],
        translation[2],
        bin.len(),
        positions.len(),
        indices.len()
    );
    let mut json = json.into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut bytes = Vec::new();
    bytes.extend(b"glTF");
    bytes.extend(2u32.to_le_bytes());
    bytes.extend((total as u32).to_le_bytes());
    bytes.extend((json.len() as u32).to_le_bytes());
    bytes.extend(b"JSON");
    bytes.extend(json);
    bytes.extend((bin.len() as u32).to_le_bytes());
    bytes.extend(b"BIN\0");
    bytes.extend(bin);
    bytes
}

fn cube_glb() -> Vec<u8> {
    let indices: Vec<u16> = cube_triangles().concat();
    glb(&CUBE_VERTICES, &indices, [0.0; 3])
}

fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut text = String::new();
    for chunk in bytes.chunks(3) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &b)| n | u32::from(b) << (16 - 8 * i));
        for i in 0..4 {
            if i <= chunk.len() {
                text.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                text.push('=');
            }
        }
    }
    text
}

fn one_triangle_gltf(buffer_uri: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "buffers":[{{"byteLength":36,"uri":"{buffer_uri}"}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[2,3,0]}}]}}"#
    )
}

fn one_triangle_positions() -> Vec<u8> {
    [[0.0f32, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect()
}

#[test]
fn obj_cube_with_quads_is_triangulated() {
    let dir = TempDir::new().unwrap();
    let mesh = load_mesh(&write(&dir, "cube.obj", cube_obj().as_bytes())).unwrap();
    assert_unit_cube(&mesh, 8);
}

#[test]
fn obj_models_are_merged_with_offset_indices() {
    let dir = TempDir::new().unwrap();
    let text = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 5\nv 1 0 5\nv 0 1 5\nf 4 5 6\n";
    let mesh = load_mesh(&write(&dir, "two.OBJ", text.as_bytes())).unwrap();
    assert_eq!(mesh.triangles, vec![[0, 1, 2], [3, 4, 5]]);
    assert_eq!(mesh.vertices[3], [0.0, 0.0, 5.0]);
}

#[test]
fn ascii_stl_cube_welds_to_eight_vertices() {
    let dir = TempDir::new().unwrap();
    let text = ascii_stl(&cube_corner_triangles());
    let mesh = load_mesh(&write(&dir, "cube.stl", text.as_bytes())).unwrap();
    assert_unit_cube(&mesh, 8);
}

#[test]
fn binary_stl_cube_loads_even_with_a_solid_header() {
    let dir = TempDir::new().unwrap();
    let bytes = binary_stl(b"solid exported by a CAD tool", &cube_corner_triangles());
    let mesh = load_mesh(&write(&dir, "cube.STL", &bytes)).unwrap();
    assert_unit_cube(&mesh, 8);
}

#[test]
fn ascii_ply_cube_with_quads_is_fan_triangulated() {
    let dir = TempDir::new().unwrap();
    let faces: Vec<Vec<i64>> = CUBE_QUADS
        .iter()
        .map(|q| q.iter().map(|&i| i64::from(i)).collect())
        .collect();
    let text = ascii_ply(&CUBE_VERTICES, &faces);
    let mesh = load_mesh(&write(&dir, "cube.ply", text.as_bytes())).unwrap();
    assert_unit_cube(&mesh, 8);
}

#[test]
fn binary_ply_with_double_vertices_and_vertex_index_loads() {
    let dir = TempDir::new().unwrap();
    let vertices: Vec<[f64; 3]> = CUBE_VERTICES.iter().map(|v| v.map(f64::from)).collect();
    let faces: Vec<[u32; 3]> = cube_triangles().iter().map(|t| t.map(u32::from)).collect();
    let bytes = binary_ply_with_doubles(&vertices, &faces);
    let mesh = load_mesh(&write(&dir, "cube.ply", &bytes)).unwrap();
    assert_unit_cube(&mesh, 8);
    assert_eq!(mesh.triangles[1], [0, 2, 1]);
}

#[test]
fn glb_cube_loads() {
    let dir = TempDir::new().unwrap();
    let mesh = load_mesh(&write(&dir, "cube.glb", &cube_glb())).unwrap();
    assert_unit_cube(&mesh, 8);
}

#[test]
fn glb_one_triangle_gets_its_node_translation() {
    let dir = TempDir::new().unwrap();
    let bytes = glb(
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 2],
        [10.0, 0.0, -2.0],
    );
    let mesh = load_mesh(&write(&dir, "triangle.glb", &bytes)).unwrap();
    assert_eq!(
        mesh,
        TriMesh {
            vertices: vec![[10.0, 0.0, -2.0], [11.0, 0.0, -2.0], [10.0, 1.0, -2.0]],
            triangles: vec![[0, 1, 2]],
        }
    );
}

#[test]
fn embedded_gltf_without_indices_loads() {
    let dir = TempDir::new().unwrap();
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64(&one_triangle_positions())
    );
    let path = write(&dir, "triangle.gltf", one_triangle_gltf(&uri).as_bytes());
    let mesh = load_mesh(&path).unwrap();
    assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
    assert_eq!(mesh.vertices[2], [0.0, 3.0, 0.0]);
}

#[test]
fn gltf_with_external_buffer_is_refused() {
    let dir = TempDir::new().unwrap();
    write(&dir, "triangle.bin", &one_triangle_positions());
    let path = write(
        &dir,
        "triangle.gltf",
        one_triangle_gltf("triangle.bin").as_bytes(),
    );
    assert_eq!(
        load_mesh(&path),
        Err(MeshError::GltfExternalBuffer {
            uri: "triangle.bin".to_string()
        })
    );
}

#[test]
fn format_comes_from_the_extension_case_insensitively() {
    assert_eq!(mesh_format("a/b.Glb".as_ref()), Ok(MeshFormat::Glb));
    assert_eq!(mesh_format("x.PLY".as_ref()), Ok(MeshFormat::Ply));
    assert_eq!(
        mesh_format("scan.fbx".as_ref()),
        Err(MeshError::UnsupportedExtension {
            extension: "fbx".to_string()
        })
    );
    assert_eq!(
        mesh_format("noextension".as_ref()),
        Err(MeshError::UnsupportedExtension {
            extension: String::new()
        })
    );
}

#[test]
fn missing_file_and_directory_are_io_errors_that_say_which() {
    let dir = TempDir::new().unwrap();
    assert_eq!(
        load_mesh(&dir.path().join("missing.obj")),
        Err(MeshError::Io {
            reason: "file not found".to_string()
        })
    );
    std::fs::create_dir(dir.path().join("folder.obj")).unwrap();
    assert_eq!(
        load_mesh(&dir.path().join("folder.obj")),
        Err(MeshError::Io {
            reason: "it is a directory, not a file".to_string()
        })
    );
}

#[test]
fn file_over_the_size_limit_is_refused_before_reading() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("huge.stl");
    let file = std::fs::File::create(&path).unwrap();
    file.set_len(256 * 1024 * 1024 + 1).unwrap();
    assert_eq!(
        load_mesh(&path),
        Err(MeshError::TooLarge {
            bytes: 268_435_457,
            limit: 268_435_456
        })
    );
}

fn decode_error(format: MeshFormat, reason: &str) -> Result<TriMesh, MeshError> {
    Err(MeshError::Decode {
        format,
        reason: reason.to_string(),
    })
}

#[test]
fn binary_garbage_is_a_decode_error_in_every_format() {
    let dir = TempDir::new().unwrap();
    let garbage: Vec<u8> = (0..200u32).map(|i| (i * 73 + 11) as u8).collect();
    for name in ["g.stl", "g.ply", "g.glb", "g.obj"] {
        let result = load_mesh(&write(&dir, name, &garbage));
        assert!(
            matches!(result, Err(MeshError::Decode { .. })),
            "{name}: {result:?}"
        );
    }
}

#[test]
fn empty_file_errors() {
    let dir = TempDir::new().unwrap();
    assert_eq!(
        load_mesh(&write(&dir, "e.obj", b"")),
        Err(MeshError::NoTriangles)
    );
    assert_eq!(
        load_mesh(&write(&dir, "e.stl", b"")),
        decode_error(
            MeshFormat::Stl,
            "not an ASCII STL (no \"solid\" line) and too short for a binary STL (0 bytes, the header alone is 84)"
        )
    );
    for name in ["e.ply", "e.glb"] {
        let result = load_mesh(&write(&dir, name, b""));
        assert!(
            matches!(result, Err(MeshError::Decode { .. })),
            "{name}: {result:?}"
        );
    }
}

#[test]
fn truncated_files_are_decode_errors() {
    let dir = TempDir::new().unwrap();
    let stl = binary_stl(b"binary", &cube_corner_triangles());
    assert_eq!(
        load_mesh(&write(&dir, "t.stl", &stl[..stl.len() - 10])),
        decode_error(
            MeshFormat::Stl,
            "binary STL is truncated: its header declares 12 triangles (684 bytes) but the file has 674 bytes"
        )
    );
    let vertices: Vec<[f64; 3]> = CUBE_VERTICES.iter().map(|v| v.map(f64::from)).collect();
    let ply = binary_ply_with_doubles(&vertices, &[[0, 1, 2], [0, 2, 3]]);
    let result = load_mesh(&write(&dir, "t.ply", &ply[..ply.len() - 5]));
    assert!(
        matches!(
            result,
            Err(MeshError::Decode {
                format: MeshFormat::Ply,
                ..
            })
        ),
        "{result:?}"
    );
    let glb = cube_glb();
    let result = load_mesh(&write(&dir, "t.glb", &glb[..glb.len() - 20]));
    assert!(
        matches!(
            result,
            Err(MeshError::Decode {
                format: MeshFormat::Glb,
                ..
            })
        ),
        "{result:?}"
    );
}

#[test]
fn nan_vertex_is_reported_by_index() {
    let dir = TempDir::new().unwrap();
    let obj = "v 0 0 0\nv 1 0 0\nv 0 NaN 0\nf 1 2 3\n";
    assert_eq!(
        load_mesh(&write(&dir, "nan.obj", obj.as_bytes())),
        Err(MeshError::NonFiniteVertex { index: 2 })
    );
    let ply = binary_ply_with_doubles(
        &[[0.0, 0.0, 0.0], [f64::INFINITY, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[[0, 1, 2]],
    );
    assert_eq!(
        load_mesh(&write(&dir, "inf.ply", &ply)),
        Err(MeshError::NonFiniteVertex { index: 1 })
    );
}

#[test]
fn out_of_range_index_is_reported_with_its_triangle() {
    let dir = TempDir::new().unwrap();
    let text = ascii_ply(&CUBE_VERTICES[..3], &[vec![0, 1, 2], vec![0, 2, 5]]);
    assert_eq!(
        load_mesh(&write(&dir, "bad.ply", text.as_bytes())),
        Err(MeshError::IndexOutOfRange {
            triangle: 1,
            index: 5,
            vertices: 3
        })
    );
    let text = ascii_ply(&CUBE_VERTICES[..3], &[vec![0, -1, 2]]);
    assert_eq!(
        load_mesh(&write(&dir, "negative.ply", text.as_bytes())),
        Err(MeshError::IndexOutOfRange {
            triangle: 0,
            index: -1,
            vertices: 3
        })
    );
    let bytes = glb(&CUBE_VERTICES[..3], &[0, 1, 3], [0.0; 3]);
    assert_eq!(
        load_mesh(&write(&dir, "bad.glb", &bytes)),
        Err(MeshError::IndexOutOfRange {
            triangle: 0,
            index: 3,
            vertices: 3
        })
    );
}

#[test]
fn files_without_faces_have_no_triangles() {
    let dir = TempDir::new().unwrap();
    let ply = ascii_ply(&CUBE_VERTICES, &[]);
    assert_eq!(
        load_mesh(&write(&dir, "points.ply", ply.as_bytes())),
        Err(MeshError::NoTriangles)
    );
    assert_eq!(
        load_mesh(&write(&dir, "points.obj", b"v 0 0 0\nv 1 0 0\nl 1 2\n")),
        Err(MeshError::NoTriangles)
    );
    assert_eq!(
        load_mesh(&write(&dir, "empty.stl", &binary_stl(b"", &[]))),
        Err(MeshError::NoTriangles)
    );
}

#[test]
fn stl_with_too_many_triangles_is_refused_before_parsing() {
    let dir = TempDir::new().unwrap();
    let mut bytes = vec![0u8; 84 + 50 * 2_000_001];
    bytes[80..84].copy_from_slice(&2_000_001u32.to_le_bytes());
    assert_eq!(
        load_mesh(&write(&dir, "many.stl", &bytes)),
        Err(MeshError::TooManyTriangles {
            triangles: 2_000_001,
            limit: MAX_TRIANGLES
        })
    );
}

#[test]
fn stats_count_zero_area_triangles() {
    let mesh = TriMesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.0, -1.0],
        ],
        triangles: vec![[0, 1, 3], [0, 1, 2], [1, 1, 3], [0, 1, 9]],
    };
    let stats = mesh_stats(&mesh);
    assert_eq!(stats.degenerate_triangles, 3);
    assert_eq!(stats.bbox_min, [0.0, 0.0, -1.0]);
    assert_eq!(stats.bbox_max, [2.0, 1.0, 0.0]);
}

#[test]
fn error_messages_are_one_actionable_line() {
    let cases = [
        (
            MeshError::Io {
                reason: "file not found".into(),
            },
            "cannot read the mesh file: file not found",
        ),
        (
            MeshError::TooLarge {
                bytes: 300,
                limit: 200,
            },
            "mesh file is 300 bytes, larger than the limit of 200 bytes; simplify the mesh",
        ),
        (
            MeshError::UnsupportedExtension {
                extension: "fbx".into(),
            },
            "unsupported mesh file extension `fbx`: use .obj, .stl, .ply, .glb or a self-contained .gltf",
        ),
        (
            MeshError::GltfExternalBuffer {
                uri: "a.bin".into(),
            },
            "the .gltf file refers to the external file `a.bin`; export a single .glb or embed the buffers",
        ),
        (
            MeshError::Decode {
                format: MeshFormat::Ply,
                reason: "bad header".into(),
            },
            "cannot decode the PLY mesh: bad header",
        ),
        (
            MeshError::NoTriangles,
            "the mesh has no triangles (only points, lines or nothing); export it with its faces",
        ),
        (
            MeshError::NonFiniteVertex { index: 4 },
            "mesh vertex 4 has a NaN or infinite coordinate",
        ),
        (
            MeshError::IndexOutOfRange {
                triangle: 1,
                index: 9,
                vertices: 3,
            },
            "mesh triangle 1 refers to vertex 9, but the mesh has 3 vertices",
        ),
        (
            MeshError::TooManyTriangles {
                triangles: 5,
                limit: 4,
            },
            "the mesh has 5 triangles, more than the limit of 4; decimate it first",
        ),
    ];
    for (error, message) in cases {
        assert_eq!(error.to_string(), message);
    }
}
