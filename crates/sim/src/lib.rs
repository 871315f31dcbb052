//! # within-reach-sim: the simulated world
//!
//! A kinematic robot (from URDF) in front of a table, with stereo cameras that render by ray
//! casting, touch sensing and contact checks with `parry3d`. It knows nothing of learning.
//!
//! ## What the learner may see, and what it may not
//! [`World`] is the learner's view: joint angles ([`World::arm_angles`], [`World::head_angles`]),
//! pixels ([`World::render_stereo`]) and the touch report of each arm step ([`ArmOutcome`]).
//! Geometry (link poses, the object's position, projections, the camera angles that fixate a
//! point) lives in `oracle` only, behind the cargo feature `oracle`, which only the evaluation,
//! tests and experiments enable: the learner's crates build without it.
//!
//! ## Deviations from the paper's Gazebo world
//! - Objects never move: there are no dynamics, contacts are geometric queries.
//! - The arm is position-controlled: a step adds a bounded `delta q`, clamped to the joint limits;
//!   a step that would push a link into the table, the object or the body beyond
//!   [`SimConfig::contact_tolerance`] is refused (`blocked`) and the arm stays where it was.
//! - Cameras render each link's visual shapes (primitives, and meshes' triangles, each in its
//!   URDF material's colour; a link without visuals shows its collision shapes) with Lambert
//!   shading; there are no shadows, textures or lens effects. A mesh's contacts are its convex
//!   hull's.
//!
//! ## Frames
//! World: z up, the robot faces +y, its base at the origin, the table top is the plane z = 0 over
//! x in [-0.8, 0.8] m, y in [0.4, 1.2] m. A camera looks along its link's +y axis, image up is the
//! link's +z axis, image right is the link's +x axis.

// Joint vectors are indexed in parallel (angles, limits, role indices): index loops read best.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod body;
pub mod config;
pub mod error;
pub mod image;
pub mod math;
pub mod mesh;
pub mod mount;
#[cfg(feature = "oracle")]
pub mod oracle;
pub mod render;
pub mod robot;
pub mod roles;
pub mod scene;
pub mod shape;
pub mod touch;
pub mod world;

pub use body::RobotFiles;
pub use config::SimConfig;
pub use error::SimError;
pub use image::{GreyImage, RgbImage};
pub use robot::Robot;
pub use roles::Roles;
pub use scene::{Colour, ObjectKind, ObjectSet, ObjectShape, Scene};
pub use touch::Touch;
pub use world::{ArmOutcome, Side, World, WorldState};

/// Folder of the default robot, relative to the workspace root.
pub const DEFAULT_ROBOT: &str = "assets/robots/within-reach";
/// Path of the default robot URDF, relative to the workspace root.
pub const DEFAULT_URDF: &str = "assets/robots/within-reach/robot.urdf";
/// Path of the default roles file, relative to the workspace root.
pub const DEFAULT_ROLES: &str = "assets/robots/within-reach/roles.toml";

/// The default robot and roles, compiled into the library so that a binary works from any
/// directory. `World::default_robot` uses these.
pub mod assets {
    /// Text of `assets/robots/within-reach/robot.urdf`.
    pub const URDF: &str = include_str!("../../../assets/robots/within-reach/robot.urdf");
    /// Text of `assets/robots/within-reach/roles.toml`.
    pub const ROLES: &str = include_str!("../../../assets/robots/within-reach/roles.toml");

    /// The built-in robot with a 6-joint arm (its wrist yaw made fixed) and 6 touch areas (the
    /// index's and middle finger's proximal areas no longer sensed), as (URDF, roles) texts: a
    /// body of other widths for tests and examples.
    pub fn six_joint_variant() -> (String, String) {
        let urdf = URDF.replace(
            r#"<joint name="wrist_yaw" type="revolute">"#,
            r#"<joint name="wrist_yaw" type="fixed">"#,
        );
        let roles = ROLES
            .replace(r#", "wrist_yaw"]"#, "]")
            .replace(
                "rest = [1.4, -0.54, 1.39, -0.61, 0.25, -0.67, 0.26]",
                "rest = [1.4, -0.54, 1.39, -0.61, 0.25, -0.67]",
            )
            .replace(
                "q0 = [-0.2, 0.05, -1.15, -0.95, 1.2, 0.2, 0.25]",
                "q0 = [-0.2, 0.05, -1.15, -0.95, 1.2, 0.2]",
            )
            .replace(r#"areas = ["index_proximal", "#, "areas = [")
            .replace(r#""middle_proximal", "#, "");
        assert!(
            urdf != URDF && roles != ROLES,
            "the built-in texts changed: update the variant"
        );
        (urdf, roles)
    }
}
