//! `[[obstacles]] world = "world.yml"` (cuRobo) and `scene = "room.scene"` (MoveIt):
//! each file read into [`WorldObject`]s at the edge, then every object written as the
//! obstacle entry a scene file would hold (a box, sphere, cylinder, capsule, hull or
//! mesh), so a world file and the same world in TOML build the same obstacles.

use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::spec::{
    self, BoxSpec, MeshObstacleSpec, ObstacleSpec, PoseSpec, RoundSpec, ScaleSpec, SphereSpec,
};
use super::{Ctx, Pose};
use crate::error::Result;
use crate::geometry::TriMesh;

/// A placement: translation (m) and a quaternion (x, y, z, w) as written, not
/// normalised (the scene normalises it on load, as it does a TOML `quat`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    pub xyz: [f64; 3],
    pub quat: [f64; 4],
}

impl Placed {
    pub fn identity() -> Self {
        Placed {
            xyz: [0.0; 3],
            quat: [0.0, 0.0, 0.0, 1.0],
        }
    }

    fn q(&self) -> Quaternion<f64> {
        Quaternion::new(self.quat[3], self.quat[0], self.quat[1], self.quat[2])
    }

    fn unit(&self) -> Result<UnitQuaternion<f64>, String> {
        let q = self.q();
        if !(q.norm().is_finite() && q.norm() > 1e-12) {
            return Err(format!("quaternion {:?} has no direction", self.quat));
        }
        Ok(UnitQuaternion::from_quaternion(q))
    }

    /// `self * b`: the quaternions multiplied as written (so an identity on either
    /// side leaves the other's numbers as they are), the translation turned by
    /// `self`'s rotation.
    pub fn then(&self, b: &Placed) -> Result<Placed, String> {
        let t = self.unit()? * Vector3::from(b.xyz) + Vector3::from(self.xyz);
        let q = self.q() * b.q();
        Ok(Placed {
            xyz: [t.x, t.y, t.z],
            quat: [q.i, q.j, q.k, q.w],
        })
    }

    /// The frame of a segment from `base` to `tip`: its middle, z along it.
    pub fn segment(base: [f64; 3], tip: [f64; 3]) -> Result<Placed, String> {
        let (b, t) = (Vector3::from(base), Vector3::from(tip));
        let axis = t - b;
        if !(axis.norm().is_finite() && axis.norm() > 0.0) {
            return Err("the ends coincide".into());
        }
        let mid = (b + t) * 0.5;
        let quat = if axis.x == 0.0 && axis.y == 0.0 && axis.z > 0.0 {
            [0.0, 0.0, 0.0, 1.0]
        } else {
            let r = UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap_or_else(|| {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
            [r.i, r.j, r.k, r.w]
        };
        Ok(Placed {
            xyz: [mid.x, mid.y, mid.z],
            quat,
        })
    }

    fn spec(&self) -> PoseSpec {
        PoseSpec::xyz_quat(self.xyz, self.quat)
    }

    /// A scene pose (rpy or quat) as a placement.
    fn from_spec(p: &PoseSpec) -> Placed {
        let quat = match (p.quat, p.rpy) {
            (Some(q), _) => q,
            (None, Some(r)) => {
                let u = UnitQuaternion::from_euler_angles(r[0], r[1], r[2]);
                [u.i, u.j, u.k, u.w]
            }
            (None, None) => [0.0, 0.0, 0.0, 1.0],
        };
        Placed { xyz: p.xyz, quat }
    }
}

/// One shape of a world object, in the object's frame.
#[derive(Debug, Clone)]
pub enum WorldKind {
    /// Full edges (m).
    Box {
        size: [f64; 3],
    },
    Sphere {
        radius: f64,
    },
    /// Along z, centred (m).
    Cylinder {
        radius: f64,
        length: f64,
    },
    /// Along z, centred; `length` is the straight part (m).
    Capsule {
        radius: f64,
        length: f64,
    },
    /// Along z, centred: the base at -length/2, the tip at +length/2 (m).
    Cone {
        radius: f64,
        length: f64,
    },
    /// A mesh file, scaled per axis.
    Mesh {
        file: PathBuf,
        scale: [f64; 3],
    },
    /// A mesh given in the world file itself.
    Inline(TriMesh),
}

/// A named object of a world file: its pose and its shapes.
#[derive(Debug, Clone)]
pub struct WorldObject {
    pub name: String,
    pub world_from_object: Placed,
    pub shapes: Vec<(Placed, WorldKind)>,
}

/// One obstacle entry to build: its key in errors, the entry, and, for a shape of an
/// object with several, the object's name and pose (its pieces are then kept in the
/// object's frame, so a live pose of the object moves them all).
pub(in crate::scene) struct Entry {
    pub key: String,
    pub spec: ObstacleSpec,
    pub object: Option<(String, Pose)>,
}

/// Circumscribed polygon sides of a cone's base (as the robot's cylinders).
const CONE_SIDES: usize = 32;

/// The scene's obstacle entries with every world file replaced by its objects' entries.
pub(in crate::scene) fn expand(
    ctx: &Ctx,
    list: &[ObstacleSpec],
    resolve: &dyn Fn(&str) -> PathBuf,
) -> Result<Vec<Entry>> {
    let mut out = Vec::new();
    for (i, o) in list.iter().enumerate() {
        let key = if o.name.is_empty() {
            format!("obstacles[{i}]")
        } else {
            format!("obstacles[{i}] ('{}')", o.name)
        };
        if let Some(m) = &o.inline_mesh {
            out.push(Entry {
                spec: inline_entry(ctx, &key, o, m)?,
                key,
                object: None,
            });
            continue;
        }
        let (file, what) = match (&o.world, &o.scene) {
            (None, None) => {
                out.push(Entry {
                    key,
                    spec: o.clone(),
                    object: None,
                });
                continue;
            }
            (Some(w), None) => (w, "world"),
            (None, Some(s)) => (s, "scene"),
            (Some(_), Some(_)) => return Err(ctx.err(&key, "give world or scene, not both")),
        };
        if o.kinds().len() > 1 {
            return Err(ctx.err(
                &key,
                format!("a {what} file is an obstacle of its own: give it alone"),
            ));
        }
        let (name, pose) = file.parts();
        let k = format!("{key}.{what}");
        let offset = match pose {
            Some(p) => {
                ctx.pose(&format!("{k}.pose"), p)?;
                Placed::from_spec(p)
            }
            None => Placed::identity(),
        };
        let path = resolve(name);
        let path = std::path::absolute(&path).unwrap_or(path);
        let objects = if what == "world" {
            super::curobo_world::read(&path)
        } else {
            super::moveit_scene::read(&path)
        }
        .map_err(|m| ctx.err(&k, format!("'{}': {m}", path.display())))?;
        for obj in objects {
            let err = |m: String| {
                ctx.err(
                    &k,
                    format!("'{}': object '{}': {m}", path.display(), obj.name),
                )
            };
            if obj.name.contains('#') {
                return Err(err(
                    "a name may not hold '#' (it names the pieces of meshes)".into(),
                ));
            }
            let full = if o.name.is_empty() {
                obj.name.clone()
            } else {
                format!("{}/{}", o.name, obj.name)
            };
            let world_from_object = offset.then(&obj.world_from_object).map_err(err)?;
            let several = obj.shapes.len() > 1;
            let object = if several {
                let p = ctx.pose(&k, &world_from_object.spec())?;
                Some((full.clone(), p))
            } else {
                None
            };
            for (s, (object_from_shape, kind)) in obj.shapes.iter().enumerate() {
                let at = world_from_object.then(object_from_shape).map_err(err)?;
                let name = if several {
                    format!("{full}#{s}")
                } else {
                    full.clone()
                };
                let spec = entry(name, kind, &at, &path).map_err(err)?;
                out.push(Entry {
                    key: format!("{k} ('{}')", spec.name),
                    spec,
                    object: object.clone(),
                });
            }
        }
    }
    Ok(out)
}

/// An `inline_mesh` entry as the mesh entry of its content-named OBJ, its arrays
/// checked (finite, within range, indices naming vertices).
fn inline_entry(
    ctx: &Ctx,
    key: &str,
    o: &ObstacleSpec,
    m: &spec::InlineMeshSpec,
) -> Result<ObstacleSpec> {
    let k = format!("{key}.inline_mesh");
    if o.kinds().len() > 1 {
        return Err(ctx.err(
            key,
            "an inline mesh is an obstacle of its own: give it alone",
        ));
    }
    if m.triangles.is_empty() || m.triangles.len() > crate::geometry::MAX_MESH_TRIANGLES {
        return Err(ctx.err(
            format!("{k}.triangles"),
            format!(
                "{} triangles: give 1 to {}",
                m.triangles.len(),
                crate::geometry::MAX_MESH_TRIANGLES
            ),
        ));
    }
    for (i, v) in m.vertices.iter().enumerate() {
        ctx.finite(&format!("{k}.vertices[{i}]"), v)?;
        crate::robot::check_coordinates(v).map_err(|e| ctx.err(format!("{k}.vertices[{i}]"), e))?;
    }
    if let Some((i, t)) = m
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|v| *v as usize >= m.vertices.len()))
    {
        return Err(ctx.err(
            format!("{k}.triangles[{i}]"),
            format!(
                "{t:?} names a vertex beyond the {} given (indices from 0)",
                m.vertices.len()
            ),
        ));
    }
    let mesh = TriMesh {
        vertices: m.vertices.clone(),
        triangles: m.triangles.clone(),
    };
    let file = inline_file(&mesh).map_err(|e| ctx.err(&k, e))?;
    Ok(ObstacleSpec {
        name: o.name.clone(),
        mesh: Some(MeshObstacleSpec {
            file: file.to_string_lossy().into_owned(),
            pose: m.pose.clone(),
            scale: m.scale.clone(),
            concavity: None,
            resolution: None,
            max_pieces: None,
        }),
        ..ObstacleSpec::default()
    })
}

/// The obstacle entry of one shape placed at `at` in the world.
fn entry(name: String, kind: &WorldKind, at: &Placed, file: &Path) -> Result<ObstacleSpec, String> {
    let mut o = ObstacleSpec {
        name,
        ..ObstacleSpec::default()
    };
    match kind {
        WorldKind::Box { size } => {
            o.box_ = Some(BoxSpec {
                centre: at.xyz,
                size: *size,
                rpy: [0.0; 3],
                quat: Some(at.quat),
            })
        }
        WorldKind::Sphere { radius } => {
            o.sphere = Some(SphereSpec {
                centre: at.xyz,
                radius: *radius,
            })
        }
        WorldKind::Cylinder { radius, length } => {
            o.cylinder = Some(RoundSpec {
                radius: *radius,
                length: *length,
                pose: Some(at.spec()),
            })
        }
        WorldKind::Capsule { radius, length } => {
            o.capsule = Some(RoundSpec {
                radius: *radius,
                length: *length,
                pose: Some(at.spec()),
            })
        }
        WorldKind::Cone { radius, length } => {
            if !(*radius > 0.0 && *length > 0.0) {
                return Err(format!(
                    "cone radius {radius}, length {length}: both must be positive"
                ));
            }
            let r = at.unit()?;
            let t = Vector3::from(at.xyz);
            let rr = radius / (std::f64::consts::PI / CONE_SIDES as f64).cos();
            let mut pts: Vec<[f64; 3]> = (0..CONE_SIDES)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / CONE_SIDES as f64;
                    Vector3::new(rr * a.cos(), rr * a.sin(), -0.5 * length)
                })
                .chain([Vector3::new(0.0, 0.0, 0.5 * length)])
                .map(|p| {
                    let w = r * p + t;
                    [w.x, w.y, w.z]
                })
                .collect();
            pts.dedup();
            o.hull = Some(pts);
        }
        WorldKind::Mesh { file, scale } => o.mesh = Some(mesh_entry(file, *scale, at)),
        WorldKind::Inline(mesh) => {
            let f = inline_file(mesh).map_err(|m| {
                format!(
                    "its mesh could not be kept for decomposing: {m} (from '{}')",
                    file.display()
                )
            })?;
            o.mesh = Some(mesh_entry(&f, [1.0; 3], at));
        }
    }
    Ok(o)
}

fn mesh_entry(file: &Path, scale: [f64; 3], at: &Placed) -> MeshObstacleSpec {
    MeshObstacleSpec {
        file: file.to_string_lossy().into_owned(),
        pose: Some(at.spec()),
        scale: Some(ScaleSpec::PerAxis(scale)),
        concavity: None,
        resolution: None,
        max_pieces: None,
    }
}

/// An inline mesh saved as an OBJ named by its content, in the cache folder (or the
/// temporary folder when the cache is off), so it is decomposed, cached and replayed
/// as a mesh file is.
fn inline_file(mesh: &TriMesh) -> Result<PathBuf, String> {
    let mut text = String::with_capacity(40 * (mesh.vertices.len() + mesh.triangles.len()));
    for v in &mesh.vertices {
        text.push_str(&format!("v {:?} {:?} {:?}\n", v[0], v[1], v[2]));
    }
    for t in &mesh.triangles {
        text.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    let h = super::imported::fnv1a(super::imported::FNV_START, text.as_bytes());
    let dir = crate::robot::cache_dir()
        .unwrap_or_else(|| std::env::temp_dir().join("postgrasp"))
        .join("scene-meshes");
    let file = dir.join(format!("{h:016x}.obj"));
    if file.is_file() {
        return Ok(file);
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| format!("'{}': {}", dir.display(), crate::error::os_message(&e)))?;
    let held =
        crate::tempfiles::TempPath::new(file.with_extension(format!("tmp{}", std::process::id())));
    std::fs::write(held.path(), text).map_err(|e| {
        format!(
            "'{}': {}",
            held.path().display(),
            crate::error::os_message(&e)
        )
    })?;
    std::fs::rename(held.path(), &file)
        .map_err(|e| format!("'{}': {}", file.display(), crate::error::os_message(&e)))?;
    Ok(file)
}
