//! Math types (re-exported from `parry3d`, which wraps `glam`) and the few helpers the crate needs.

pub use parry3d::math::{Pose, Real, Rot3, Vec3};

/// The rotation of a URDF `rpy` triple: `R = Rz(yaw) * Ry(pitch) * Rx(roll)`.
pub fn rot_from_rpy(roll: f32, pitch: f32, yaw: f32) -> Rot3 {
    Rot3::from_euler(parry3d::glamx::EulerRot::ZYX, yaw, pitch, roll)
}

/// A pose from a URDF `<origin xyz rpy>`.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Vec3::new(xyz[0] as f32, xyz[1] as f32, xyz[2] as f32),
        rot_from_rpy(rpy[0] as f32, rpy[1] as f32, rpy[2] as f32),
    )
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut r = a % two_pi;
    if r > std::f32::consts::PI {
        r -= two_pi;
    } else if r <= -std::f32::consts::PI {
        r += two_pi;
    }
    r
}

/// Solves the 3 x 3 system `a x = b` by Cramer's rule; `None` when `a` is singular.
pub fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&a);
    if d.abs() < 1e-18 {
        return None;
    }
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        *xc = det(&m) / d;
    }
    Some(x)
}
