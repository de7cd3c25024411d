//! Mesh files (STL binary and ASCII, OBJ) read into vertices, and `package://` paths
//! resolved as ROS does.

use std::path::{Path, PathBuf};

/// Where `package://NAME/rest` and relative mesh paths of a URDF are looked up.
#[derive(Debug, Clone, Default)]
pub struct MeshResolver {
    /// The URDF's folder: plain relative paths are relative to it.
    pub urdf_dir: PathBuf,
    /// Folders that hold packages (package `NAME` is `DIR/NAME`), searched in order:
    /// the scene's `package_paths`, then `ROS_PACKAGE_PATH` (colon-separated).
    pub package_paths: Vec<PathBuf>,
}

impl MeshResolver {
    /// A resolver for a URDF in `urdf_dir`, with `package_paths` first and then the
    /// folders of `ROS_PACKAGE_PATH`.
    pub fn new(urdf_dir: &Path, package_paths: Vec<PathBuf>) -> Self {
        let mut paths = package_paths;
        if let Ok(env) = std::env::var("ROS_PACKAGE_PATH") {
            paths.extend(env.split(':').filter(|s| !s.is_empty()).map(PathBuf::from));
        }
        Self {
            urdf_dir: urdf_dir.to_path_buf(),
            package_paths: paths,
        }
    }

    /// The file a mesh reference names, or every path tried (for the error).
    pub fn resolve(&self, filename: &str) -> Result<PathBuf, Vec<PathBuf>> {
        let tried: Vec<PathBuf> = if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            // a package folder DIR/NAME, or DIR itself when it is the package
            self.package_paths
                .iter()
                .flat_map(|d| {
                    let mut v = vec![d.join(package).join(inner)];
                    if d.file_name().is_some_and(|n| n == package) {
                        v.push(d.join(inner));
                    }
                    v
                })
                .collect()
        } else if let Some(abs) = filename.strip_prefix("file://") {
            vec![PathBuf::from(abs)]
        } else {
            let p = Path::new(filename);
            vec![if p.is_absolute() {
                p.to_path_buf()
            } else {
                self.urdf_dir.join(p)
            }]
        };
        match tried.iter().find(|p| p.is_file()) {
            Some(p) => Ok(p.clone()),
            None => Err(tried),
        }
    }
}

/// The vertices of a mesh file (m, after `scale`), by extension: `.stl` (binary or
/// ASCII) or `.obj`. Errors name the problem; the caller adds the link.
pub fn read_mesh_vertices(path: &Path, scale: [f64; 3]) -> Result<Vec<[f64; 3]>, String> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let raw: Vec<[f64; 3]> = match ext.as_str() {
        "stl" => {
            let mut f = std::fs::File::open(path)
                .map_err(|e| format!("cannot open: {}", crate::error::os_message(&e)))?;
            let mesh =
                stl_io::read_stl(&mut f).map_err(|e| format!("not a readable STL file: {e}"))?;
            mesh.vertices
                .iter()
                .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
                .collect()
        }
        "obj" => {
            let (models, _) = tobj::load_obj(
                path,
                &tobj::LoadOptions {
                    triangulate: true,
                    single_index: false,
                    ignore_points: true,
                    ignore_lines: true,
                },
            )
            .map_err(|e| format!("not a readable OBJ file: {e}"))?;
            models
                .iter()
                .flat_map(|m| {
                    m.mesh
                        .positions
                        .chunks_exact(3)
                        .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
                })
                .collect()
        }
        "dae" => {
            return Err(
                "COLLADA (.dae) collision meshes are not read; convert it to STL or OBJ".into(),
            );
        }
        other => {
            return Err(format!(
                "unknown mesh format '.{other}' (STL and OBJ are read)"
            ));
        }
    };
    if raw.is_empty() {
        return Err("the mesh has no vertices".into());
    }
    if let Some(v) = raw.iter().find(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(format!("vertex {v:?} is not finite"));
    }
    Ok(raw
        .into_iter()
        .map(|v| [v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]])
        .collect())
}
