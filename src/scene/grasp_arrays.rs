//! Grasps from the generators people use: NumPy `.npy` / `.npz` arrays of
//! `(N, 4, 4)` homogeneous poses (Contact-GraspNet's `pred_grasps_cam` and most
//! others) or GraspNet's `(N, 17)` grasp arrays (`[score, width, height, depth,
//! rotation (3 x 3, row-major), translation (3), object_id]`). Read with npyz,
//! converted at the edge into poses; each generator's gripper frame is moved to the
//! robot's TCP by the file's `frame` offset (`generator_from_tcp`). A GraspNet pose is
//! taken at its fingertips: the grasp point moved `depth` along the approach (x).

use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};

use crate::robot::Pose;

/// One grasp read from an array: its pose (`source_from_generator`; GraspNet's at its
/// fingertips), and where the generator gives them, its width (m) and score.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrayGrasp {
    pub pose: Pose,
    pub width: Option<f64>,
    pub score: Option<f64>,
}

/// Most grasps read from one array.
pub const MAX_ARRAY_GRASPS: usize = 10_000_000;

fn read_f64(npy: npyz::NpyFile<impl std::io::Read>) -> Result<(Vec<u64>, Vec<f64>), String> {
    if npy.uses_pickled_array() {
        return Err(
            "the array holds Python objects (pickled, which can run code, so it is not opened); for Contact-GraspNet's predictions run `python3 -m postgrasp.convert contact-graspnet IN.npz OUT.npz`, or save a plain float array, e.g. np.concatenate(list(pred_grasps_cam.values()))"
                .into(),
        );
    }
    if npy.order() != npyz::Order::C {
        return Err("the array is in Fortran order; save it in C order".into());
    }
    let shape = npy.shape().to_vec();
    // checked: a header may give any shape
    let limit = (MAX_ARRAY_GRASPS * 17) as u64;
    let n = shape
        .iter()
        .try_fold(1u64, |acc, d| acc.checked_mul(*d).filter(|v| *v <= limit))
        .ok_or_else(|| format!("the shape {shape:?} holds more than {limit} values: too large"))?;
    let dtype = npy.dtype();
    let bad = |e: std::io::Error| format!("the data cannot be read: {e}");
    let values: Vec<f64> = match &dtype {
        npyz::DType::Plain(t) if t.type_char() == npyz::TypeChar::Float && t.size_field() == 8 => {
            npy.into_vec::<f64>().map_err(bad)?
        }
        npyz::DType::Plain(t) if t.type_char() == npyz::TypeChar::Float && t.size_field() == 4 => {
            npy.into_vec::<f32>()
                .map_err(bad)?
                .into_iter()
                .map(|v| v as f64)
                .collect()
        }
        other => {
            return Err(format!(
                "dtype {} is not read (float32 or float64 arrays are)",
                other.descr()
            ));
        }
    };
    if values.len() as u64 != n {
        return Err(format!(
            "the shape {shape:?} needs {n} values, the file holds {}: truncated",
            values.len()
        ));
    }
    Ok((shape, values))
}

/// The array in an `.npy` file, or the one named `key` in an `.npz` (the only one when
/// `key` is not given).
pub fn read_array(path: &Path, key: Option<&str>) -> Result<(Vec<u64>, Vec<f64>), String> {
    let ext = crate::geometry::extension(path);
    let open = || crate::geometry::open_buffered(path);
    match ext.as_str() {
        "npy" => {
            if key.is_some() {
                return Err("key names an array of an .npz file; an .npy holds one".into());
            }
            let npy = npyz::NpyFile::new(open()?)
                .map_err(|e| format!("not a readable .npy file: {e}"))?;
            read_f64(npy)
        }
        "npz" => {
            let mut z = npyz::npz::NpzArchive::new(open()?)
                .map_err(|e| format!("not a readable .npz file: {e}"))?;
            let names: Vec<String> = z.array_names().map(str::to_string).collect();
            let name = match key {
                Some(k) => k.to_string(),
                None if names.len() == 1 => names[0].clone(),
                None => {
                    return Err(format!(
                        "the .npz holds {} arrays ({}): name one with key",
                        names.len(),
                        names.join(", ")
                    ));
                }
            };
            let npy = z
                .by_name(&name)
                .map_err(|e| format!("array '{name}' cannot be read: {e}"))?
                .ok_or_else(|| {
                    format!(
                        "no array '{name}' in the .npz (it holds: {})",
                        names.join(", ")
                    )
                })?;
            read_f64(npy).map_err(|m| format!("array '{name}': {m}"))
        }
        other => Err(format!("'.{other}' is not a NumPy file (.npy, .npz)")),
    }
}

/// A rotation from a 3 x 3 block that should be one: orthonormal to 1e-4 and right
/// handed, re-orthonormalised; else an error naming the row.
fn rotation(m: Matrix3<f64>, row: usize) -> Result<Rotation3<f64>, String> {
    let err = (m.transpose() * m - Matrix3::identity()).abs().max();
    if !(err < 1e-4 && m.determinant() > 0.0) {
        return Err(format!(
            "grasp {row}: the rotation is not a rotation (|R^T R - I| = {err:.2e}, det {:.3})",
            m.determinant()
        ));
    }
    Ok(Rotation3::from_matrix(&m))
}

/// Grasps from an array of shape `(N, 4, 4)` (poses; `format = "poses"`) or `(N, 17)`
/// (`format = "graspnet"`); `None` guesses from the shape.
pub fn array_grasps(
    shape: &[u64],
    v: &[f64],
    format: Option<&str>,
) -> Result<Vec<ArrayGrasp>, String> {
    let kind = match (format, shape) {
        (Some("poses") | None, [_, 4, 4]) => "poses",
        (Some("graspnet") | None, [_, 17]) => "graspnet",
        (Some(f), _) if f != "poses" && f != "graspnet" => {
            return Err(format!("format '{f}' is not one of poses, graspnet"));
        }
        (f, s) => {
            return Err(format!(
                "shape {s:?} is not {}",
                match f {
                    Some("graspnet") => "(N, 17) (GraspNet)",
                    Some("poses") => "(N, 4, 4)",
                    _ => "(N, 4, 4) poses or (N, 17) GraspNet grasps",
                }
            ));
        }
    };
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        let stride = if kind == "poses" { 16 } else { 17 };
        return Err(format!(
            "grasp {}: a value is not finite ({})",
            i / stride,
            v[i]
        ));
    }
    let n = shape[0] as usize;
    if n == 0 {
        return Err("the array holds no grasps".into());
    }
    (0..n)
        .map(|g| {
            if kind == "poses" {
                let m = &v[g * 16..(g + 1) * 16];
                if (m[12].abs() + m[13].abs() + m[14].abs() + (m[15] - 1.0).abs()) > 1e-6 {
                    return Err(format!("grasp {g}: the last row is not [0, 0, 0, 1]"));
                }
                let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
                let t = [m[3], m[7], m[11]];
                crate::robot::check_coordinates(&t).map_err(|e| format!("grasp {g}: {e}"))?;
                Ok(ArrayGrasp {
                    pose: Pose::from_parts(Translation3::from(Vector3::from(t)), rotation(r, g)?),
                    width: None,
                    score: None,
                })
            } else {
                let a = &v[g * 17..(g + 1) * 17];
                let r = Matrix3::new(a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12]);
                let t = [a[13], a[14], a[15]];
                crate::robot::check_coordinates(&t).map_err(|e| format!("grasp {g}: {e}"))?;
                if a[1].is_nan() || a[1] < 0.0 {
                    return Err(format!(
                        "grasp {g}: width {} m (column 1) must be 0 or more",
                        a[1]
                    ));
                }
                if a[3] < 0.0 || a[3] > 1.0 {
                    return Err(format!(
                        "grasp {g}: depth {} m (column 3) must lie in [0, 1]",
                        a[3]
                    ));
                }
                // GraspNet's hand is placed with its fingertips `depth` ahead of the
                // grasp point along the approach (x), as its collision detector does
                let at = Pose::from_parts(Translation3::from(Vector3::from(t)), rotation(r, g)?);
                Ok(ArrayGrasp {
                    pose: at * Translation3::new(a[3], 0.0, 0.0),
                    width: Some(a[1]),
                    score: Some(a[0]),
                })
            }
        })
        .collect()
}
