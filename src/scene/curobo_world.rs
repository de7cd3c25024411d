//! cuRobo's world YAML (`WorldConfig.from_dict`): top-level `cuboid`, `sphere`,
//! `capsule`, `cylinder` and `mesh` tables of named entries, poses as
//! `[x, y, z, qw, qx, qy, qz]`. Read into [`WorldObject`]s.

use std::path::Path;

use indexmap::IndexMap;
use serde::Deserialize;

use super::world_files::{Placed, WorldKind, WorldObject};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct World {
    #[serde(default)]
    cuboid: IndexMap<String, Cuboid>,
    #[serde(default)]
    sphere: IndexMap<String, Sphere>,
    #[serde(default)]
    capsule: IndexMap<String, Capsule>,
    #[serde(default)]
    cylinder: IndexMap<String, Cylinder>,
    #[serde(default)]
    mesh: IndexMap<String, Mesh>,
    /// Refused with a reason (no occupancy grid is read from a world file).
    voxel: Option<serde::de::IgnoredAny>,
    blox: Option<serde::de::IgnoredAny>,
}

/// Looks, not shape: what every cuRobo obstacle may also carry (read and dropped).
type Looks = Option<serde::de::IgnoredAny>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Cuboid {
    dims: [f64; 3],
    pose: [f64; 7],
    #[serde(default, rename = "color")]
    _color: Looks,
    #[serde(default, rename = "texture")]
    _texture: Looks,
    #[serde(default, rename = "material")]
    _material: Looks,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Sphere {
    radius: f64,
    /// Older files: the centre (cuRobo reads it as the pose with no rotation).
    position: Option<[f64; 3]>,
    pose: Option<[f64; 7]>,
    #[serde(default, rename = "color")]
    _color: Looks,
    #[serde(default, rename = "texture")]
    _texture: Looks,
    #[serde(default, rename = "material")]
    _material: Looks,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Capsule {
    radius: f64,
    /// The segment's ends in the capsule's frame.
    base: [f64; 3],
    tip: [f64; 3],
    pose: [f64; 7],
    #[serde(default, rename = "color")]
    _color: Looks,
    #[serde(default, rename = "texture")]
    _texture: Looks,
    #[serde(default, rename = "material")]
    _material: Looks,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Cylinder {
    radius: f64,
    height: f64,
    pose: [f64; 7],
    #[serde(default, rename = "color")]
    _color: Looks,
    #[serde(default, rename = "texture")]
    _texture: Looks,
    #[serde(default, rename = "material")]
    _material: Looks,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Mesh {
    file_path: Option<String>,
    pose: [f64; 7],
    scale: Option<[f64; 3]>,
    vertices: Option<serde::de::IgnoredAny>,
    faces: Option<serde::de::IgnoredAny>,
    #[serde(default, rename = "color")]
    _color: Looks,
    #[serde(default, rename = "texture")]
    _texture: Looks,
    #[serde(default, rename = "material")]
    _material: Looks,
}

/// cuRobo's `[x, y, z, qw, qx, qy, qz]` as a placement (quaternion stored x, y, z, w).
fn placed(p: &[f64; 7]) -> Placed {
    Placed {
        xyz: [p[0], p[1], p[2]],
        quat: [p[4], p[5], p[6], p[3]],
    }
}

/// The objects of a cuRobo world file, in the file's order within each kind, the
/// kinds in the order cuboid, sphere, capsule, cylinder, mesh. Mesh paths are taken
/// relative to the file's folder. Errors name the line or the entry.
pub fn read(file: &Path) -> Result<Vec<WorldObject>, String> {
    let bytes = crate::geometry::read_regular_file(file)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| "not UTF-8 text".to_string())?;
    let w: World = serde_saphyr::from_str(text).map_err(|e| {
        // the first line: the place and the reason (the rest is a picture of the file)
        let text = e.to_string();
        let first = text.lines().next().unwrap_or("").trim();
        format!(
            "not a cuRobo world YAML: {}",
            first.strip_prefix("error: ").unwrap_or(first)
        )
    })?;
    if w.voxel.is_some() || w.blox.is_some() {
        return Err(
            "'voxel' / 'blox' entries are not read from a world file (give the scan as a cloud obstacle)"
                .into(),
        );
    }
    let dir = file.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    let one = |name: &str, at: Placed, kind: WorldKind| WorldObject {
        name: name.to_string(),
        world_from_object: at,
        shapes: vec![(Placed::identity(), kind)],
    };
    for (name, c) in &w.cuboid {
        out.push(one(name, placed(&c.pose), WorldKind::Box { size: c.dims }));
    }
    for (name, s) in &w.sphere {
        let at = match (&s.pose, &s.position) {
            (Some(p), _) => placed(p),
            (None, Some(c)) => Placed {
                xyz: *c,
                quat: [0.0, 0.0, 0.0, 1.0],
            },
            (None, None) => return Err(format!("sphere '{name}': give pose or position")),
        };
        out.push(one(name, at, WorldKind::Sphere { radius: s.radius }));
    }
    for (name, c) in &w.capsule {
        let shape = Placed::segment(c.base, c.tip)
            .map_err(|m| format!("capsule '{name}': base {:?}, tip {:?}: {m}", c.base, c.tip))?;
        let length = (0..3)
            .map(|a| (c.tip[a] - c.base[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        out.push(WorldObject {
            name: name.clone(),
            world_from_object: placed(&c.pose),
            shapes: vec![(
                shape,
                WorldKind::Capsule {
                    radius: c.radius,
                    length,
                },
            )],
        });
    }
    for (name, c) in &w.cylinder {
        out.push(one(
            name,
            placed(&c.pose),
            WorldKind::Cylinder {
                radius: c.radius,
                length: c.height,
            },
        ));
    }
    for (name, m) in &w.mesh {
        if m.vertices.is_some() || m.faces.is_some() {
            return Err(format!(
                "mesh '{name}': inline vertices and faces are not read from a world file (save them as OBJ and give file_path)"
            ));
        }
        let f = m
            .file_path
            .as_deref()
            .ok_or_else(|| format!("mesh '{name}': no file_path"))?;
        out.push(one(
            name,
            placed(&m.pose),
            WorldKind::Mesh {
                file: dir.join(f),
                scale: m.scale.unwrap_or([1.0; 3]),
            },
        ));
    }
    if out.is_empty() {
        return Err("the world holds no cuboid, sphere, capsule, cylinder or mesh".into());
    }
    Ok(out)
}
