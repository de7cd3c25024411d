//! Sampling a motion: waypoints resampled evenly by arc length, poses interpolated,
//! a trajectory refined.

use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};

use crate::robot::Pose;

/// One row of a pose file: its name (if given), pose and width (m, if given).
/// Samples spaced evenly along waypoints: length `|dp| + w * angle`, translation
/// linear, rotation by slerp.
pub fn resample_waypoints(way: &[Pose], samples: usize, rotation_weight: f64) -> Vec<Pose> {
    let seg: Vec<f64> = way
        .windows(2)
        .map(|w| {
            (w[1].translation.vector - w[0].translation.vector).norm()
                + rotation_weight * (w[0].rotation.inverse() * w[1].rotation).angle()
        })
        .collect();
    let total: f64 = seg.iter().sum();
    let uniform = total.is_nan() || total <= 0.0;
    let n_seg = seg.len();
    (0..samples)
        .map(|k| {
            let f = k as f64 / (samples - 1) as f64;
            let (i, t) = if uniform {
                let x = f * n_seg as f64;
                let i = (x.floor() as usize).min(n_seg - 1);
                (i, x - i as f64)
            } else {
                let target = f * total;
                let mut acc = 0.0;
                let mut pick = (n_seg - 1, 1.0);
                for (i, l) in seg.iter().enumerate() {
                    if target <= acc + l || i == n_seg - 1 {
                        pick = (
                            i,
                            if *l > 0.0 {
                                ((target - acc) / l).clamp(0.0, 1.0)
                            } else {
                                0.0
                            },
                        );
                        break;
                    }
                    acc += l;
                }
                pick
            };
            interpolate(&way[i], &way[i + 1], t)
        })
        .collect()
}

/// Linear translation and slerp rotation between two poses.
pub fn interpolate(a: &Pose, b: &Pose, t: f64) -> Pose {
    let tr = a.translation.vector.lerp(&b.translation.vector, t);
    Pose::from_parts(Translation3::from(tr), a.rotation.slerp(&b.rotation, t))
}

/// Insert `factor - 1` interpolated poses between consecutive samples.
pub fn refine(traj: &[Pose], factor: usize) -> Vec<Pose> {
    let mut out = Vec::with_capacity((traj.len() - 1) * factor + 1);
    for w in traj.windows(2) {
        for s in 0..factor {
            out.push(interpolate(&w[0], &w[1], s as f64 / factor as f64));
        }
    }
    if let Some(last) = traj.last() {
        out.push(*last);
    }
    out
}

pub(super) fn frame_from_z_x(z: Vector3<f64>, x: Vector3<f64>) -> Rotation3<f64> {
    let z = z.normalize();
    let x = (x - z * z.dot(&x)).normalize();
    let y = z.cross(&x);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]))
}

pub(super) fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![0.5 * (a + b)];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}
