//! The scene's grasps: listed, read from files, generated from the object, filtered.

use std::path::PathBuf;

use nalgebra::Vector3;

use super::spec::SceneSpec;
use super::*;
use crate::error::Result;

/// The grasps the scene lists (`[[grasps]]`, `[[grasp_sweeps]]`, `grasp_files`), in
/// that order, with the widths files give (GraspNet).
pub(in crate::scene) fn listed_grasps(
    ctx: &Ctx,
    spec: &SceneSpec,
    resolve: &dyn Fn(&str) -> PathBuf,
    trajectory: &[Pose],
) -> Result<Vec<Grasp>> {
    let mut grasps = Vec::new();
    for (i, g) in spec.grasps.iter().enumerate() {
        grasps.push(Grasp {
            name: g
                .name
                .clone()
                .unwrap_or_else(|| format!("g{}", grasps.len() + 1)),
            object_from_grasp: ctx.pose(&format!("grasps[{i}].pose"), &g.pose)?,
            width: None,
            score: None,
        });
    }
    for (i, s) in spec.grasp_sweeps.iter().enumerate() {
        let key = format!("grasp_sweeps[{i}]");
        grasps.extend(sweep_grasps(ctx, &key, s)?);
    }
    for (i, f) in spec.grasp_files.iter().enumerate() {
        let key = format!("grasp_files[{i}]");
        let (path, array_key, format, frame, columns) = match f {
            spec::GraspFileSpec::Path(p) => (p.clone(), None, None, None, None),
            spec::GraspFileSpec::Table(t) => (
                t.file.clone(),
                t.key.clone(),
                t.format.clone(),
                t.frame.clone(),
                t.columns.clone(),
            ),
        };
        let file = resolve(&path);
        let generator_from_tcp = match &frame {
            Some(p) => ctx.pose(&format!("{key}.frame"), p)?,
            None => Pose::identity(),
        };
        let object_from_source = match f {
            spec::GraspFileSpec::Path(_) => Pose::identity(),
            spec::GraspFileSpec::Table(t) => source_frame(ctx, &key, t, trajectory)?,
        };
        let ext = crate::geometry::extension(&file);
        let stem = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        if ext == "npy" || ext == "npz" {
            if columns.is_some() {
                return Err(ctx.err(
                    format!("{key}.columns"),
                    "columns are for CSV files without a header; a NumPy file's layout is its format",
                ));
            }
            let (shape, values) = grasp_arrays::read_array(&file, array_key.as_deref())
                .map_err(|m| ctx.err(&key, format!("'{}': {m}", file.display())))?;
            let mut got = grasp_arrays::array_grasps(&shape, &values, format.as_deref())
                .map_err(|m| ctx.err(&key, format!("'{}': {m}", file.display())))?;
            if let spec::GraspFileSpec::Table(t) = f {
                for (what, name) in [("scores", &t.scores), ("widths", &t.widths)] {
                    let Some(name) = name else { continue };
                    let k = format!("{key}.{what}");
                    let (s, v) = grasp_arrays::read_array(&file, Some(name))
                        .map_err(|m| ctx.err(&k, format!("'{}': {m}", file.display())))?;
                    let n = got.len() as u64;
                    if !(s == [n] || s == [n, 1]) {
                        return Err(ctx.err(
                            &k,
                            format!(
                                "array '{name}' has shape {s:?}: one value per grasp is ({n},)"
                            ),
                        ));
                    }
                    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                        return Err(ctx.err(&k, format!("grasp {i}: {} is not finite", v[i])));
                    }
                    for (g, x) in got.iter_mut().zip(&v) {
                        if what == "scores" {
                            g.score = Some(*x);
                        } else if *x < 0.0 {
                            return Err(ctx.err(&k, format!("{x} m is not a width (>= 0)")));
                        } else {
                            g.width = Some(*x);
                        }
                    }
                }
            }
            for (k, g) in got.into_iter().enumerate() {
                grasps.push(Grasp {
                    name: format!("{stem}-{}", k + 1),
                    object_from_grasp: object_from_source * g.pose * generator_from_tcp,
                    width: g.width,
                    score: g.score,
                });
            }
            continue;
        }
        let named_arrays =
            matches!(f, spec::GraspFileSpec::Table(t) if t.scores.is_some() || t.widths.is_some());
        if array_key.is_some() || format.is_some() || named_arrays {
            return Err(ctx.err(
                &key,
                "key, format, scores and widths are for NumPy files (.npy, .npz); CSV and JSON hold poses",
            ));
        }
        if columns.is_some() && ext == "json" {
            return Err(ctx.err(
                format!("{key}.columns"),
                "columns are for CSV files without a header; JSON names its fields",
            ));
        }
        let text = ctx.read_text(&key, &file)?;
        let fctx = Ctx { file: &file };
        let scored = |rows: Vec<PoseRow>| -> Vec<grasp_sweeps::ScoredRow> {
            rows.into_iter().map(|(n, p, w)| (n, p, w, None)).collect()
        };
        let rows = match (&columns, ext == "json") {
            (_, true) => json_grasps(&fctx, &text)?,
            (Some(c), false) => {
                let columns_key = format!("{key}.columns");
                super::pose_rows::pose_rows_in_columns(
                    &fctx,
                    &text,
                    "grasps",
                    (c, &columns_key),
                    true,
                )
                .map(scored)
                .map_err(|e| match e {
                    // an error in `columns` is the scene's, not the CSV file's
                    crate::Error::Scene {
                        key: k, message, ..
                    } if k == columns_key => ctx.err(k, message),
                    e => e,
                })?
            }
            (None, false) => scored(pose_rows(&fctx, &text, "grasps", true)?),
        };
        if rows.is_empty() {
            return Err(fctx.err("grasps", "the file holds no grasps"));
        }
        for (k, (name, pose, width, score)) in rows.into_iter().enumerate() {
            grasps.push(Grasp {
                name: name.unwrap_or_else(|| format!("{stem}-{}", k + 1)),
                object_from_grasp: object_from_source * pose * generator_from_tcp,
                width,
                score,
            });
        }
    }
    Ok(grasps)
}

/// `object_from_source`: the frame a grasp file's poses are in (`coordinates`), seen
/// from the object at trajectory sample `at_sample`.
fn source_frame(
    ctx: &Ctx,
    key: &str,
    t: &spec::GraspFileTable,
    trajectory: &[Pose],
) -> Result<Pose> {
    let coords = t.coordinates.as_deref().unwrap_or("object");
    if coords != "camera" && t.world_from_camera.is_some() {
        return Err(ctx.err(
            format!("{key}.world_from_camera"),
            "is for coordinates = \"camera\"",
        ));
    }
    if coords == "object" {
        if t.at_sample.is_some() {
            return Err(ctx.err(
                format!("{key}.at_sample"),
                "is for coordinates = \"world\" or \"camera\" (object-frame grasps need no object pose)",
            ));
        }
        return Ok(Pose::identity());
    }
    let k = t.at_sample.unwrap_or(0);
    let world_from_object = trajectory.get(k).ok_or_else(|| {
        ctx.err(
            format!("{key}.at_sample"),
            format!(
                "sample {k}: the trajectory has {} samples (0-based)",
                trajectory.len()
            ),
        )
    })?;
    let world_from_source = match coords {
        "world" => Pose::identity(),
        "camera" => {
            let p = t.world_from_camera.as_ref().ok_or_else(|| {
                ctx.err(
                    format!("{key}.world_from_camera"),
                    "coordinates = \"camera\" needs the camera's pose in the world",
                )
            })?;
            ctx.pose(&format!("{key}.world_from_camera"), p)?
        }
        other => {
            return Err(ctx.err(
                format!("{key}.coordinates"),
                format!("'{other}': give \"object\", \"world\" or \"camera\""),
            ));
        }
    };
    Ok(world_from_object.inverse() * world_from_source)
}

/// The object's surface (vertices, triangles; a cloud has none) as the synthesis read
/// it, for the pictures.
pub(in crate::scene) type Surface = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// The synthesised grasps (with their widths), the object's surface and a note for the
/// scene's warnings.
pub(in crate::scene) type Synthesized = (Vec<Grasp>, Surface, String);

/// Grasps generated from `[grasp_synthesis]`'s object (antipodal or learned) for the
/// hand `gripper`, with their widths, the object's surface and a note.
pub(in crate::scene) fn synthesized_grasps(
    ctx: &Ctx,
    gs: &spec::GraspSynthesisSpec,
    resolve: &dyn Fn(&str) -> PathBuf,
    gripper: &crate::grasp::Gripper,
) -> Result<Synthesized> {
    let key = "grasp_synthesis";
    let file = resolve(&gs.object);
    let object = crate::grasp::GraspObject::load(&file, gs.scale.unwrap_or(1.0))
        .map_err(|e| ctx.err(format!("{key}.object"), e.to_string()))?;
    let params = gs.params();
    let hint = object.size_hint(gripper.max_width);
    let s = match gs.method.as_deref().unwrap_or("antipodal") {
        "antipodal" => {
            if gs.demo.is_some() || gs.model.is_some() {
                return Err(ctx.err(key, "demo and model are for method = \"learned\""));
            }
            crate::grasp::synthesize(&object, gripper, &params)
        }
        "learned" => {
            let lp = crate::grasp::LearnedParams {
                count: params.count,
                seed: params.seed,
                check: params.clone(),
                ..Default::default()
            };
            let model = match (&gs.demo, &gs.model) {
                (Some(demo), None) => {
                    crate::grasp::LearnedModel::from_demo_file(&resolve(demo), gripper, &lp)
                        .map_err(|e| ctx.err(format!("{key}.demo"), e.to_string()))?
                }
                (None, Some(model)) => crate::grasp::LearnedModel::load(&resolve(model))
                    .map_err(|e| ctx.err(format!("{key}.model"), e.to_string()))?,
                _ => {
                    return Err(ctx.err(
                        key,
                        "method = \"learned\" needs demo or model (one of them)",
                    ));
                }
            };
            crate::grasp::generate(&model, &object, gripper, &lp, None)
        }
        other => {
            return Err(ctx.err(
                format!("{key}.method"),
                format!("'{other}': give \"antipodal\" or \"learned\""),
            ));
        }
    }
    .map_err(|e| ctx.err(key, format!("'{}': {e}", file.display())))?;
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let surface: Surface = match &object {
        crate::grasp::GraspObject::Mesh(m) => {
            let (v, t) = m.surface();
            (v.iter().map(|p| [p.x, p.y, p.z]).collect(), t.to_vec())
        }
        crate::grasp::GraspObject::Cloud(c) => (
            c.points.iter().map(|p| [p.x, p.y, p.z]).collect(),
            Vec::new(),
        ),
    };
    let mut note = format!(
        "grasp synthesis: {} grasps of '{}' ({}) from {} contact pairs",
        s.grasps.len(),
        file.display(),
        object.describe(),
        s.stats.pairs
    );
    if let Some(h) = hint {
        note.push_str(&format!("; {h}"));
    }
    let grasps = s
        .grasps
        .into_iter()
        .map(|g| Grasp {
            name: format!("{stem}-{}", g.name),
            object_from_grasp: g.object_from_tcp,
            width: Some(g.width),
            score: None,
        })
        .collect();
    Ok((grasps, surface, note))
}

/// `[grasp_filter]`: drop grasps whose approach leaves the cone or whose width exceeds
/// the limit, before any IK. Returns what each rule removed.
pub(in crate::scene) fn filter_grasps(
    ctx: &Ctx,
    gf: &spec::GraspFilterSpec,
    trajectory: &[Pose],
    grasps: &mut Vec<Grasp>,
) -> Result<Vec<String>> {
    let mut filter_notes: Vec<String> = Vec::new();

    if let Some(a) = &gf.approach {
        ctx.finite("grasp_filter.approach.axis", &a.axis)?;
        let axis = Vector3::from(a.axis);
        if axis.norm() < 1e-9 {
            return Err(ctx.err("grasp_filter.approach.axis", "a zero axis has no direction"));
        }
        if !(a.max_angle.is_finite() && (0.0..=std::f64::consts::PI).contains(&a.max_angle)) {
            return Err(ctx.err("grasp_filter.approach.max_angle", "must lie in [0, pi] rad"));
        }
        let axis = axis.normalize();
        let world_from_object = trajectory.first().copied().unwrap_or_else(Pose::identity);
        let before = grasps.len();
        let keep: Vec<bool> = grasps
            .iter()
            .map(|g: &Grasp| {
                let z = (world_from_object * g.object_from_grasp).rotation * Vector3::z();
                z.dot(&axis).clamp(-1.0, 1.0).acos() <= a.max_angle
            })
            .collect();
        keep_only(grasps, &keep);
        filter_notes.push(format!(
            "grasp filter: approach within {:.3} rad of {:?} removed {} of {before} grasps",
            a.max_angle,
            a.axis,
            before - grasps.len()
        ));
    }
    if let Some(w) = gf.max_width {
        if !(w.is_finite() && w > 0.0) {
            return Err(ctx.err("grasp_filter.max_width", "must be a finite width > 0 m"));
        }
        let before = grasps.len();
        let keep: Vec<bool> = grasps
            .iter()
            .map(|g| g.width.is_none_or(|x| x <= w))
            .collect();
        keep_only(grasps, &keep);
        filter_notes.push(format!(
            "grasp filter: width at most {w} m removed {} of {before} grasps (grasps without a width are kept)",
            before - grasps.len()
        ));
    }
    Ok(filter_notes)
}
