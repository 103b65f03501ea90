//! URDF loading, joint/link names and the mesh existence check.

use tempfile::TempDir;
use zerobot_compiler::inputs::urdf::{
    UrdfError, check_urdf_meshes, joint_names, link_names, load_urdf,
};

const ARM: &str = r#"<?xml version="1.0"?>
<robot name="arm">
  <link name="base">
    <visual><geometry><mesh filename="meshes/base.stl"/></geometry></visual>
    <collision><geometry><box size="1 1 1"/></geometry></collision>
  </link>
  <link name="forearm">
    <visual><geometry><mesh filename="meshes/forearm.obj" scale="1 1 1"/></geometry></visual>
    <collision><geometry><mesh filename="package://arm/meshes/forearm.stl"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="base"/>
    <child link="forearm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="2"/>
  </joint>
</robot>
"#;

#[test]
fn revolute_joint_is_listed() {
    let dir = TempDir::new().unwrap();
    let file = dir.path().join("arm.urdf");
    std::fs::write(&file, ARM).unwrap();
    let robot = load_urdf(&file).unwrap();
    assert_eq!(joint_names(&robot), vec!["elbow".to_string()]);
    assert_eq!(
        link_names(&robot),
        vec!["base".to_string(), "forearm".to_string()]
    );
    assert_eq!(robot.joints[0].joint_type, urdf_rs::JointType::Revolute);
    assert_eq!(robot.joints[0].limit.upper, 1.5);
}

#[test]
fn missing_and_uri_meshes_are_reported_existing_ones_are_not() {
    let dir = TempDir::new().unwrap();
    let file = dir.path().join("arm.urdf");
    std::fs::write(&file, ARM).unwrap();
    std::fs::create_dir(dir.path().join("meshes")).unwrap();
    std::fs::write(dir.path().join("meshes/base.stl"), b"solid x\nendsolid x\n").unwrap();
    let robot = load_urdf(&file).unwrap();
    assert_eq!(
        check_urdf_meshes(&robot, &file),
        vec![
            UrdfError::MissingMesh {
                link: "forearm".to_string(),
                filename: "meshes/forearm.obj".to_string()
            },
            UrdfError::UnsupportedMeshUri {
                link: "forearm".to_string(),
                filename: "package://arm/meshes/forearm.stl".to_string()
            },
        ]
    );
    assert_eq!(
        check_urdf_meshes(&robot, &file)[0].to_string(),
        "link `forearm` names mesh `meshes/forearm.obj`, which does not exist (paths are relative to the URDF file)"
    );
}

#[test]
fn malformed_urdf_is_a_decode_error() {
    let dir = TempDir::new().unwrap();
    let file = dir.path().join("bad.urdf");
    std::fs::write(&file, "<robot name=\"x\"><link name=\"a\"></robot>").unwrap();
    let result = load_urdf(&file);
    assert!(
        matches!(result, Err(UrdfError::Decode { .. })),
        "{result:?}"
    );
    std::fs::write(&file, b"\xff\xfe\x00garbage").unwrap();
    assert!(matches!(load_urdf(&file), Err(UrdfError::Decode { .. })));
}

#[test]
fn missing_urdf_is_an_io_error() {
    let dir = TempDir::new().unwrap();
    assert_eq!(
        load_urdf(&dir.path().join("none.urdf")).unwrap_err(),
        UrdfError::Io {
            reason: "file not found".to_string()
        }
    );
}
