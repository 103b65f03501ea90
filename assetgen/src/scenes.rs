//! The scene table: one synthetic view per task.

use crate::mesh::{TriMesh, Vec3};
use crate::pose::{RigidPose, quat_from_axis_angle, quat_mul};

pub const TABLE_SIZE: Vec3 = [1.2, 1.0, 0.04];
pub const TABLE_CENTER: Vec3 = [0.5, 0.0, -0.02];
pub const UP: Vec3 = [0.0, 0.0, 1.0];

pub enum BackgroundShape {
    Box {
        size: Vec3,
        center: Vec3,
    },
    /// Triangular prism over x × y at z = 0, rising along +x to `height` at x[1].
    Wedge {
        x: [f64; 2],
        y: [f64; 2],
        height: f64,
    },
    /// A mesh in world coordinates; `file` is relative to the assets root.
    Mesh {
        file: &'static str,
        mesh: TriMesh,
    },
}

pub struct Background {
    pub name: &'static str,
    pub colour: [f64; 3],
    pub shape: BackgroundShape,
}

pub struct Scene {
    pub task: &'static str,
    pub object: &'static str,
    /// World position of the reference mesh frame (its bbox centre).
    pub position: Vec3,
    /// Roll about the object's x axis, applied before the yaw (degrees).
    pub roll_deg: f64,
    pub yaw_deg: f64,
    pub eye: Vec3,
    pub target: Vec3,
    /// Backgrounds other than the table, which every scene has.
    pub backgrounds: Vec<Background>,
}

impl Scene {
    pub fn world_from_object(&self) -> RigidPose {
        let roll = quat_from_axis_angle([1.0, 0.0, 0.0], self.roll_deg.to_radians());
        let yaw = quat_from_axis_angle([0.0, 0.0, 1.0], self.yaw_deg.to_radians());
        RigidPose {
            translation: self.position,
            rotation: quat_mul(yaw, roll),
        }
    }
}

pub fn table() -> Background {
    Background {
        name: "table",
        colour: [0.55, 0.42, 0.30],
        shape: BackgroundShape::Box {
            size: TABLE_SIZE,
            center: TABLE_CENTER,
        },
    }
}

fn grey_box(name: &'static str, size: Vec3, center: Vec3) -> Background {
    Background {
        name,
        colour: [0.50, 0.52, 0.56],
        shape: BackgroundShape::Box { size, center },
    }
}

/// Yaw of the tumbler in grasp_handle: the handle (object +y) then points to azimuth
/// 90° + yaw = 60°, mostly away from the camera (straight away would be ≈ 16°: the camera sees
/// the cup from azimuth ≈ −164°). Measured with the ignored test
/// `tumbler_handle_visibility_by_yaw`: hidden for yaws −100..−50, 186 handle pixels at −30,
/// ~450 side-on (yaw 40): at −30 about 40 % of the handle shows beside the cup.
pub const TUMBLER_YAW_DEG: f64 = -30.0;

pub fn all_scenes(shelf: TriMesh) -> Vec<Scene> {
    vec![
        Scene {
            task: "multistage_book",
            object: "book",
            position: [0.5, 0.0, 0.12 + 0.0175],
            roll_deg: 0.0,
            yaw_deg: 0.0,
            eye: [0.15, -0.20, 0.45],
            target: [0.5, 0.0, 0.13],
            backgrounds: vec![grey_box("platform", [0.30, 0.30, 0.12], [0.5, 0.0, 0.06])],
        },
        Scene {
            task: "push_up_ramp",
            object: "can",
            position: [0.36, 0.0, 0.033],
            roll_deg: 90.0,
            yaw_deg: 0.0,
            eye: [0.10, -0.30, 0.35],
            target: [0.55, 0.0, 0.03],
            backgrounds: vec![
                Background {
                    name: "ramp",
                    colour: [0.35, 0.45, 0.62],
                    shape: BackgroundShape::Wedge {
                        x: [0.45, 0.75],
                        y: [-0.15, 0.15],
                        height: 0.06,
                    },
                },
                grey_box("platform", [0.20, 0.30, 0.06], [0.85, 0.0, 0.03]),
            ],
        },
        Scene {
            task: "slide_bowl",
            object: "bowl",
            position: [0.55, 0.0, 0.03],
            roll_deg: 0.0,
            yaw_deg: 0.0,
            eye: [0.20, 0.0, 0.38],
            target: [0.55, 0.0, 0.03],
            backgrounds: vec![],
        },
        Scene {
            task: "novel_poses",
            object: "tea_bottle",
            position: [0.5, 0.0, 0.10],
            roll_deg: 0.0,
            yaw_deg: 15.0,
            eye: [0.20, -0.15, 0.40],
            target: [0.5, 0.0, 0.08],
            backgrounds: vec![],
        },
        Scene {
            task: "pull_from_shelf",
            object: "bottle",
            position: [0.52, 0.0, 0.10 + 0.12],
            roll_deg: 0.0,
            yaw_deg: 0.0,
            eye: [0.10, 0.0, 0.30],
            target: [0.52, 0.0, 0.20],
            backgrounds: vec![Background {
                name: "shelf",
                colour: [0.72, 0.60, 0.44],
                shape: BackgroundShape::Mesh {
                    file: "backgrounds/shelf.obj",
                    mesh: shelf,
                },
            }],
        },
        Scene {
            task: "grasp_handle",
            object: "tumbler",
            position: [0.5, 0.0, 0.065],
            roll_deg: 0.0,
            yaw_deg: TUMBLER_YAW_DEG,
            eye: [0.15, -0.10, 0.40],
            target: [0.5, 0.0, 0.06],
            backgrounds: vec![],
        },
        Scene {
            task: "open_microwave",
            object: "microwave",
            // Body bbox centre at (0.65, 0, 0.14). The object frame (bbox centre of body plus
            // closed door and handle) sits 0.035 m toward −x of the body frame.
            position: [0.65 - 0.035, 0.0, 0.14],
            roll_deg: 0.0,
            yaw_deg: 0.0,
            eye: [-0.05, -0.40, 0.55],
            target: [0.65, 0.0, 0.14],
            backgrounds: vec![],
        },
    ]
}
