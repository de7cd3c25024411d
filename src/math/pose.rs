//! Rigid transforms. A `Pose` named `a_from_b` maps coordinates in frame `b` to frame `a`.

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid transform (rotation matrix + translation, metres), f64.
pub type Pose = IsometryMatrix3<f64>;

/// The largest coordinate (m) a pose, waypoint or IK target may have: a kilometre, far
/// beyond any robot cell, and small enough that every squared distance stays finite.
pub const MAX_COORDINATE: f64 = 1e3;

/// Rotation of a ROS-order quaternion `[x, y, z, w]`, normalised (scaled first, so huge
/// or tiny components do not overflow); `None` if zero or not finite.
pub fn quat_rotation(q: [f64; 4]) -> Option<Rotation3<f64>> {
    let m = q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(m.is_finite() && m > 0.0) {
        return None;
    }
    let v = nalgebra::Quaternion::new(q[3] / m, q[0] / m, q[1] / m, q[2] / m);
    if v.norm() < 1e-12 {
        return None;
    }
    Some(nalgebra::UnitQuaternion::from_quaternion(v).to_rotation_matrix())
}

/// `Err` naming the first coordinate that is not finite or lies beyond
/// [`MAX_COORDINATE`].
pub fn check_coordinates(xyz: &[f64; 3]) -> Result<(), String> {
    for (i, v) in xyz.iter().enumerate() {
        if !v.is_finite() {
            return Err(format!("{} = {v} is not finite", ["x", "y", "z"][i]));
        }
        if v.abs() > MAX_COORDINATE {
            return Err(format!(
                "{} = {v:e} m is beyond {MAX_COORDINATE} m (a pose that far is an input error)",
                ["x", "y", "z"][i]
            ));
        }
    }
    Ok(())
}

/// The pose from URDF-style `xyz` (m) and `rpy` (rad, fixed axes: `R = Rz(y) Ry(p) Rx(r)`).
pub fn pose_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// Row-major 4x4 homogeneous matrix of a pose.
pub fn pose_to_matrix(p: &Pose) -> [[f64; 4]; 4] {
    let r = p.rotation.matrix();
    let t = &p.translation.vector;
    let mut m = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = r[(i, j)];
        }
        m[i][3] = t[i];
    }
    m[3][3] = 1.0;
    m
}

/// The pose of a row-major 4x4 matrix (the rotation block is taken as given).
pub fn pose_from_matrix(m: &[[f64; 4]; 4]) -> Pose {
    let r = Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    );
    Pose::from_parts(
        Translation3::from(Vector3::new(m[0][3], m[1][3], m[2][3])),
        Rotation3::from_matrix_unchecked(r),
    )
}

/// A pose: `{ xyz = [x, y, z], rpy = [r, p, y] }` or `{ xyz = [..], quat = [x, y, z, w] }`.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Translation (m). Default 0.
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw (rad), fixed axes: `R = Rz(y) Ry(p) Rx(r)`.
    pub rpy: Option<[f64; 3]>,
    /// Quaternion in ROS order (x, y, z, w); normalised on load.
    pub quat: Option<[f64; 4]>,
}

impl PoseSpec {
    /// A pose from a translation (m) and roll, pitch, yaw (rad).
    pub fn xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Self {
            xyz,
            rpy: Some(rpy),
            quat: None,
        }
    }

    /// A pose from a translation (m) and a quaternion (x, y, z, w).
    pub fn xyz_quat(xyz: [f64; 3], quat: [f64; 4]) -> Self {
        Self {
            xyz,
            rpy: None,
            quat: Some(quat),
        }
    }
}
