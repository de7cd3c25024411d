//! `[[obstacles]]`: boxes, plane lists and hulls as given; meshes, clouds and URDF
//! environments as named pieces of one group, posed by the scene.

use std::path::PathBuf;

use nalgebra::{Rotation3, Translation3, Vector3};

use super::*;
use crate::error::Result;

/// What the obstacles are: every piece, the mesh decompositions, the meshes the pieces
/// came from, and the clouds as their balls.
pub(in crate::scene) type Built = (
    Vec<Obstacle>,
    Vec<DecompositionReport>,
    Vec<MeshSource>,
    Vec<ExactCloud>,
);

/// The scene's obstacles, checked, in the world frame.
pub(in crate::scene) fn obstacles(
    ctx: &Ctx,
    list: &[spec::ObstacleSpec],
    resolve: &dyn Fn(&str) -> PathBuf,
    package_paths: &[PathBuf],
) -> Result<Built> {
    let mut obstacles = Vec::new();
    let mut decompositions = Vec::new();
    let mut mesh_sources: Vec<MeshSource> = Vec::new();
    let mut clouds: Vec<ExactCloud> = Vec::new();
    let entries = super::world_files::expand(ctx, list, resolve)?;
    // the groups made so far, and the object of a world file each came from
    let mut groups: std::collections::HashMap<String, Option<String>> = Default::default();
    for e in &entries {
        let (key, o) = (&e.key, &e.spec);
        let from_before = obstacles.len();
        if o.kinds().len() != 1 {
            return Err(ctx.err(
                key,
                "give exactly one of box, planes, hull, sphere, cylinder, capsule, mesh, cloud, urdf, world, scene, inline_mesh, cloud_points",
            ));
        }
        if o.name.is_empty() {
            return Err(ctx.err(key, "an obstacle needs a name"));
        }
        if e.object.is_none() && o.name.contains('#') {
            return Err(ctx.err(
                key,
                "an obstacle name may not hold '#' (it names the pieces of meshes and clouds)",
            ));
        }
        let group = e.object.as_ref().map_or(&o.name, |g| &g.0);
        let object = e.object.as_ref().map(|g| g.0.clone());
        match groups.get(group) {
            Some(seen) if seen.is_none() || *seen != object => {
                return Err(ctx.err(key, format!("two obstacles are named '{group}'")));
            }
            _ => {
                groups.insert(group.clone(), object);
            }
        }
        // obstacles from files: pieces in the file's frame, posed by the scene
        if o.mesh.is_some() || o.cloud.is_some() || o.urdf.is_some() || o.cloud_points.is_some() {
            // a cloud's points (its frame) and voxel
            let mut cloud: Option<(std::borrow::Cow<[[f64; 3]]>, f64)> = None;
            let (pieces, pose_spec, what) = if let Some(m) = &o.mesh {
                let (pieces, report, source) =
                    mesh_entry(ctx, &format!("{key}.mesh"), &o.name, m, resolve)?;
                decompositions.push(report);
                mesh_sources.push(source);
                (pieces, m.pose.clone(), "mesh")
            } else if let Some(c) = &o.cloud_points {
                let k = format!("{key}.cloud_points");
                if c.points.is_empty() || c.points.len() > crate::geometry::MAX_CLOUD_POINTS {
                    return Err(ctx.err(
                        format!("{k}.points"),
                        format!(
                            "{} points: give 1 to {}",
                            c.points.len(),
                            crate::geometry::MAX_CLOUD_POINTS
                        ),
                    ));
                }
                for (i, p) in c.points.iter().enumerate() {
                    ctx.finite(&format!("{k}.points[{i}]"), p)?;
                    crate::robot::check_coordinates(p)
                        .map_err(|m| ctx.err(format!("{k}.points[{i}]"), m))?;
                }
                let pieces = imported::cloud_pieces(&o.name, &c.points, c.voxel)
                    .map_err(|m| ctx.err(format!("{k}.voxel"), m))?;
                cloud = Some((c.points.as_slice().into(), c.voxel));
                (pieces, c.pose.clone(), "cloud_points")
            } else if let Some(c) = &o.cloud {
                let k = format!("{key}.cloud");
                let file = resolve(&c.file);
                let points = crate::geometry::read_cloud(&file).map_err(|m| {
                    ctx.err(format!("{k}.file"), format!("'{}': {m}", file.display()))
                })?;
                let pieces = imported::cloud_pieces(&o.name, &points, c.voxel)
                    .map_err(|m| ctx.err(format!("{k}.voxel"), m))?;
                cloud = Some((points.into(), c.voxel));
                (pieces, c.pose.clone(), "cloud")
            } else {
                let u = o.urdf.as_ref().ok_or_else(|| ctx.err(key, "no urdf"))?;
                let k = format!("{key}.urdf");
                let file = resolve(&u.file);
                let (pieces, reports, sources) = imported::urdf_pieces(
                    &o.name,
                    &file,
                    package_paths,
                    &DecompositionParams::default(),
                )
                .map_err(|m| ctx.err(format!("{k}.file"), format!("'{}': {m}", file.display())))?;
                decompositions.extend(reports);
                let world_from_root = match &u.pose {
                    Some(p) => ctx.pose(&format!("{key}.urdf.pose"), p)?,
                    None => Pose::identity(),
                };
                for (mut src, root_from_mesh) in sources {
                    src.world_from_mesh = imported::matrix(&(world_from_root * root_from_mesh));
                    mesh_sources.push(src);
                }
                (pieces, u.pose.clone(), "urdf")
            };
            let world_from_obstacle = match &pose_spec {
                Some(p) => ctx.pose(&format!("{key}.{what}.pose"), p)?,
                None => Pose::identity(),
            };
            if what == "mesh"
                && let Some(src) = mesh_sources.last_mut()
            {
                src.world_from_mesh = imported::matrix(&world_from_obstacle);
            }
            if let Some((points, voxel)) = cloud {
                let first = obstacles.len();
                let key = format!("{key}.{what}");
                let c = exact_cloud(ctx, &key, &points, voxel, &world_from_obstacle)?;
                clouds.push(ExactCloud {
                    pieces: (first..first + pieces.len()).collect(),
                    ..c
                });
            }
            for piece in pieces {
                obstacles.push(Obstacle {
                    name: piece.name,
                    group: o.name.clone(),
                    planes: transform_planes(&piece.local_planes, &world_from_obstacle),
                    local_planes: piece.local_planes,
                    world_from_obstacle,
                    min_dimension: piece.min_dimension,
                    skips: None,
                });
                if obstacles.len() > MAX_OBSTACLES {
                    return Err(ctx.err(
                        key,
                        format!(
                            "more than {MAX_OBSTACLES} obstacles (pieces included): a scene takes at most {MAX_OBSTACLES}"
                        ),
                    ));
                }
            }
        } else {
            obstacles.push(shape_obstacle(ctx, key, o)?);
        }
        // the shapes of one object of a world file: kept in the object's frame
        if let Some((g, world_from_object)) = &e.object {
            let object_from_world = world_from_object.inverse();
            for x in &mut obstacles[from_before..] {
                x.local_planes = transform_planes(&x.planes, &object_from_world);
                x.world_from_obstacle = *world_from_object;
                x.group = g.clone();
            }
        }
    }
    Ok((obstacles, decompositions, mesh_sources, clouds))
}

/// A box, plane list, hull, sphere, cylinder or capsule obstacle (`key` names it in
/// errors): its planes in its own frame and in the world, its pose (a box's centre and
/// rotation, a sphere's centre, a cylinder's or capsule's pose; identity otherwise).
fn shape_obstacle(ctx: &Ctx, key: &str, o: &spec::ObstacleSpec) -> Result<Obstacle> {
    // planes in the obstacle's own frame, and its pose in the world (a box's
    // centre and rpy; identity for plane lists and hulls)
    let mut world_from_obstacle = Pose::identity();
    let (local_planes, min_dimension) = if let Some(b) = &o.box_ {
        world_from_obstacle = checked_box(ctx, key, b)?;
        (
            box_planes([0.0; 3], b.size, &Rotation3::identity()),
            b.size.iter().cloned().fold(f64::INFINITY, f64::min),
        )
    } else if let Some(rows) = &o.planes {
        if rows.is_empty() {
            return Err(ctx.err(format!("{key}.planes"), "need at least one plane"));
        }
        if rows.len() > crate::geometry::MAX_NARROW_PLANES {
            return Err(ctx.err(
                format!("{key}.planes"),
                format!(
                    "{} planes: an obstacle takes at most {} (the narrow phase's limit)",
                    rows.len(),
                    crate::geometry::MAX_NARROW_PLANES
                ),
            ));
        }
        let planes = normalise_planes(rows).map_err(|m| ctx.err(format!("{key}.planes"), m))?;
        let w = min_width_of_planes(&planes).map_err(|m| ctx.err(format!("{key}.planes"), m))?;
        if w < crate::geometry::MIN_HULL_THICKNESS {
            return Err(ctx.err(
                format!("{key}.planes"),
                format!(
                    "opposite planes are {w:.2e} m apart, less than {} m: a degenerate obstacle",
                    crate::geometry::MIN_HULL_THICKNESS
                ),
            ));
        }
        if let Some(i) = planes.iter().position(|p| p[3].abs() > 1e6) {
            return Err(ctx.err(
                format!("{key}.planes"),
                format!("plane {}: offset {} m is beyond 1e6 m", i + 1, planes[i][3]),
            ));
        }
        (planes, w)
    } else if let Some((kind, pose)) = round_shape(ctx, key, o)? {
        world_from_obstacle = pose;
        let hull = crate::robot::Shape {
            link_from_shape: Pose::identity(),
            kind,
        }
        .enclosing_obstacle_hull()
        .map_err(|m| ctx.err(key, m))?;
        if hull.planes.len() > crate::geometry::MAX_NARROW_PLANES {
            return Err(ctx.err(
                key,
                format!(
                    "its polytope has {} faces: an obstacle takes at most {}",
                    hull.planes.len(),
                    crate::geometry::MAX_NARROW_PLANES
                ),
            ));
        }
        (hull.planes, hull.thickness)
    } else {
        let pts = o.hull.as_deref().unwrap_or_default();
        for (k, p) in pts.iter().enumerate() {
            ctx.finite(&format!("{key}.hull[{k}]"), p)?;
        }
        hull_planes(pts).map_err(|m| ctx.err(format!("{key}.hull"), m))?
    };
    Ok(Obstacle {
        name: o.name.clone(),
        group: o.name.clone(),
        planes: transform_planes(&local_planes, &world_from_obstacle),
        local_planes,
        world_from_obstacle,
        min_dimension,
        skips: None,
    })
}

/// A box's pose (its centre and rpy), its numbers checked: finite, every edge at least
/// [`crate::geometry::MIN_HULL_THICKNESS`] and within the coordinate range. `key` names
/// the table holding `box` in errors.
pub(in crate::scene) fn checked_box(ctx: &Ctx, key: &str, b: &spec::BoxSpec) -> Result<Pose> {
    ctx.finite(&format!("{key}.box.centre"), &b.centre)?;
    ctx.finite(&format!("{key}.box.size"), &b.size)?;
    ctx.finite(&format!("{key}.box.rpy"), &b.rpy)?;
    let rotation = match b.quat {
        None => Rotation3::from_euler_angles(b.rpy[0], b.rpy[1], b.rpy[2]),
        Some(_) if b.rpy != [0.0; 3] => {
            return Err(ctx.err(format!("{key}.box"), "give rpy or quat, not both"));
        }
        Some(q) => {
            ctx.finite(&format!("{key}.box.quat"), &q)?;
            crate::math::pose::quat_rotation(q)
                .ok_or_else(|| ctx.err(format!("{key}.box.quat"), "zero-length quaternion"))?
        }
    };
    let thin = crate::geometry::MIN_HULL_THICKNESS;
    if b.size.iter().any(|s| *s < thin) {
        return Err(ctx.err(
            format!("{key}.box.size"),
            format!(
                "{:?}: every edge must be at least {thin} m (a thinner box is degenerate)",
                b.size
            ),
        ));
    }
    if b.size
        .iter()
        .any(|s| *s > 2.0 * crate::robot::MAX_COORDINATE)
    {
        return Err(ctx.err(
            format!("{key}.box.size"),
            format!(
                "{:?}: an edge beyond {} m is an input error (use a plane list for a half-space)",
                b.size,
                2.0 * crate::robot::MAX_COORDINATE
            ),
        ));
    }
    crate::robot::check_coordinates(&b.centre)
        .map_err(|m| ctx.err(format!("{key}.box.centre"), m))?;
    Ok(Pose::from_parts(
        Translation3::from(Vector3::from(b.centre)),
        rotation,
    ))
}

/// A sphere, cylinder or capsule entry as the robot's primitive and its pose, its
/// numbers checked (positive, finite, within the coordinate range); `None` for other
/// kinds.
fn round_shape(
    ctx: &Ctx,
    key: &str,
    o: &spec::ObstacleSpec,
) -> Result<Option<(crate::robot::ShapeKind, Pose)>> {
    use crate::robot::ShapeKind;
    let far = crate::robot::MAX_COORDINATE;
    let thin = 0.5 * crate::geometry::MIN_HULL_THICKNESS;
    let size = |what: &str, v: f64, least: f64| -> Result<()> {
        if v.is_finite() && v >= least && v <= far {
            Ok(())
        } else {
            Err(ctx.err(
                format!("{key}.{what}"),
                format!("{v}: must be a finite number in [{least}, {far}] m"),
            ))
        }
    };
    if let Some(sp) = &o.sphere {
        size("sphere.radius", sp.radius, thin)?;
        ctx.finite(&format!("{key}.sphere.centre"), &sp.centre)?;
        crate::robot::check_coordinates(&sp.centre)
            .map_err(|m| ctx.err(format!("{key}.sphere.centre"), m))?;
        let pose = Pose::from_parts(
            Translation3::from(Vector3::from(sp.centre)),
            Rotation3::identity(),
        );
        return Ok(Some((ShapeKind::Sphere { radius: sp.radius }, pose)));
    }
    let (what, r, capsule) = match (&o.cylinder, &o.capsule) {
        (Some(c), _) => ("cylinder", c, false),
        (None, Some(c)) => ("capsule", c, true),
        (None, None) => return Ok(None),
    };
    size(&format!("{what}.radius"), r.radius, thin)?;
    size(
        &format!("{what}.length"),
        r.length,
        if capsule { 0.0 } else { 2.0 * thin },
    )?;
    let pose = match &r.pose {
        Some(p) => ctx.pose(&format!("{key}.{what}.pose"), p)?,
        None => Pose::identity(),
    };
    let kind = if capsule {
        ShapeKind::Capsule {
            radius: r.radius,
            length: r.length,
        }
    } else {
        ShapeKind::Cylinder {
            radius: r.radius,
            length: r.length,
        }
    };
    Ok(Some((kind, pose)))
}

/// A mesh entry (`key` its place, `name` the obstacle's): its pieces in the mesh's
/// frame, what decomposing it did, and its source (posed at the identity).
fn mesh_entry(
    ctx: &Ctx,
    k: &str,
    name: &str,
    m: &spec::MeshObstacleSpec,
    resolve: &dyn Fn(&str) -> PathBuf,
) -> Result<(Vec<imported::Piece>, DecompositionReport, MeshSource)> {
    let file = resolve(&m.file);
    let scale = match &m.scale {
        None => [1.0; 3],
        Some(spec::ScaleSpec::Uniform(v)) => [*v; 3],
        Some(spec::ScaleSpec::PerAxis(v)) => *v,
    };
    if !scale.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= 1e3) {
        return Err(ctx.err(
            format!("{k}.scale"),
            format!("{scale:?}: each scale must be a finite number in (0, 1000]"),
        ));
    }
    let d = DecompositionParams::default();
    let params = DecompositionParams {
        concavity: m.concavity.unwrap_or(d.concavity),
        resolution: m.resolution.unwrap_or(d.resolution),
        max_pieces: m.max_pieces.unwrap_or(d.max_pieces),
        ..d
    };
    if !(params.concavity.is_finite() && (0.0..=1.0).contains(&params.concavity)) {
        return Err(ctx.err(format!("{k}.concavity"), "must lie in [0, 1]"));
    }
    if !(8..=512).contains(&params.resolution) {
        return Err(ctx.err(format!("{k}.resolution"), "must lie in 8..=512"));
    }
    if !(1..=256).contains(&params.max_pieces) {
        return Err(ctx.err(format!("{k}.max_pieces"), "must lie in 1..=256"));
    }
    let (pieces, report) = imported::mesh_pieces(name, &file, scale, &params)
        .map_err(|m| ctx.err(format!("{k}.file"), format!("'{}': {m}", file.display())))?;
    // posed by the caller, once the pose is known
    let source = MeshSource {
        file: std::fs::canonicalize(&file).unwrap_or(file.clone()),
        scale,
        world_from_mesh: imported::matrix(&Pose::identity()),
        pieces: pieces.iter().map(|x| x.name.clone()).collect(),
    };
    Ok((pieces, report, source))
}

/// A cloud's points (its frame; `voxel` m) as balls in the world at
/// `world_from_cloud` (its pieces for the caller to fill).
fn exact_cloud(
    ctx: &Ctx,
    key: &str,
    points: &[[f64; 3]],
    voxel: f64,
    world_from_cloud: &Pose,
) -> Result<ExactCloud> {
    let world: Vec<[f64; 3]> = points
        .iter()
        .map(|p| {
            (world_from_cloud * nalgebra::Point3::from(*p))
                .coords
                .into()
        })
        .collect();
    let balls = crate::geometry::BallCloud::new(world, imported::CLOUD_BALL * voxel)
        .map_err(|m| ctx.err(key, m))?;
    Ok(ExactCloud {
        balls: std::sync::Arc::new(balls),
        pieces: Vec::new(),
    })
}
