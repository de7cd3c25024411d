//! Where a URDF's `package://NAME/rest`, `file://` and relative mesh references point,
//! looked up as ROS does and as users lay out their folders.

use std::path::{Path, PathBuf};

/// How a mesh reference was found: the route that matched, for `check`'s report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Route {
    /// The scene's `package_paths`, `--package-path` or `pg.Robot(package_paths=...)`.
    PackagePaths,
    /// A folder of `ROS_PACKAGE_PATH`.
    RosPackagePath,
    /// `<prefix>/share/NAME` of `AMENT_PREFIX_PATH`.
    AmentPrefixPath,
    /// Upward from the URDF's folder: an ancestor that is the package (its name, or its
    /// `package.xml`), or that holds a folder of the package's name.
    Upward,
    /// A `file://` URI.
    FileUri,
    /// A plain path, relative to the URDF's folder or absolute.
    Relative,
}

impl Route {
    /// The route as the docs name it.
    pub fn label(self) -> &'static str {
        match self {
            Route::PackagePaths => "package_paths",
            Route::RosPackagePath => "ROS_PACKAGE_PATH",
            Route::AmentPrefixPath => "AMENT_PREFIX_PATH",
            Route::Upward => "upward from the URDF",
            Route::FileUri => "file://",
            Route::Relative => "relative to the URDF",
        }
    }
}

/// Where `package://NAME/rest` and relative mesh paths of a URDF are looked up.
#[derive(Debug, Clone, Default)]
pub struct MeshResolver {
    /// The URDF's folder: plain relative paths are relative to it, and the upward
    /// search starts there.
    pub urdf_dir: PathBuf,
    /// Folders given by the user, searched first.
    pub package_paths: Vec<PathBuf>,
    /// The folders of `ROS_PACKAGE_PATH` (colon-separated), searched next.
    pub ros_package_path: Vec<PathBuf>,
    /// The prefixes of `AMENT_PREFIX_PATH`: package `NAME` is `<prefix>/share/NAME`.
    pub ament_prefixes: Vec<PathBuf>,
}

/// One place a reference was looked for: the route and the path.
pub type Tried = (Route, PathBuf);

fn env_paths(var: &str) -> Vec<PathBuf> {
    std::env::var_os(var)
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default()
}

/// The `<name>` of the `package.xml` in `dir`, if there is one.
fn package_xml_name(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("package.xml")).ok()?;
    let doc = roxmltree::Document::parse(&text).ok()?;
    doc.root_element()
        .children()
        .find(|n| n.has_tag_name("name"))
        .and_then(|n| n.text())
        .map(|t| t.trim().to_string())
}

/// True when `dir` is the package `name`: it is named so, or its `package.xml` says so.
fn is_package(dir: &Path, name: &str) -> bool {
    dir.file_name().is_some_and(|n| n == name) || package_xml_name(dir).as_deref() == Some(name)
}

impl MeshResolver {
    /// A resolver for a URDF in `urdf_dir`: `package_paths` first, then the folders of
    /// `ROS_PACKAGE_PATH`, then `AMENT_PREFIX_PATH`, then upward from `urdf_dir`.
    pub fn new(urdf_dir: &Path, package_paths: Vec<PathBuf>) -> Self {
        Self {
            urdf_dir: urdf_dir.to_path_buf(),
            package_paths,
            ros_package_path: env_paths("ROS_PACKAGE_PATH"),
            ament_prefixes: env_paths("AMENT_PREFIX_PATH"),
        }
    }

    /// Every place `package://NAME/rest` may be, in the order they are tried.
    fn package_candidates(&self, name: &str, rest: &str) -> Vec<Tried> {
        let mut out = Vec::new();
        let folders = |route: Route, dirs: &[PathBuf], out: &mut Vec<Tried>| {
            for d in dirs {
                if is_package(d, name) {
                    out.push((route, d.join(rest)));
                }
                out.push((route, d.join(name).join(rest)));
            }
        };
        folders(Route::PackagePaths, &self.package_paths, &mut out);
        folders(Route::RosPackagePath, &self.ros_package_path, &mut out);
        for p in &self.ament_prefixes {
            out.push((
                Route::AmentPrefixPath,
                p.join("share").join(name).join(rest),
            ));
        }
        let start = std::fs::canonicalize(&self.urdf_dir).unwrap_or_else(|_| self.urdf_dir.clone());
        for a in start.ancestors() {
            if is_package(a, name) {
                out.push((Route::Upward, a.join(rest)));
            }
            out.push((Route::Upward, a.join(name).join(rest)));
        }
        out
    }

    /// The file a mesh reference names and the route that found it, or every place
    /// tried, in order (for the error).
    pub fn resolve_with_route(&self, filename: &str) -> Result<(PathBuf, Route), Vec<Tried>> {
        let tried: Vec<Tried> = if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            self.package_candidates(package, inner)
        } else {
            let (route, p) = match filename.strip_prefix("file://") {
                Some(p) => (Route::FileUri, Path::new(p)),
                None => (Route::Relative, Path::new(filename)),
            };
            vec![(route, self.urdf_dir.join(p))]
        };
        match tried.iter().find(|(_, p)| p.is_file()) {
            Some((r, p)) => Ok((p.clone(), *r)),
            None => Err(tried),
        }
    }

    /// The file a mesh reference names, or every path tried (for the error).
    pub fn resolve(&self, filename: &str) -> Result<PathBuf, Vec<Tried>> {
        self.resolve_with_route(filename).map(|(p, _)| p)
    }
}

/// "not found; tried, in order: ..." for a reference no route found.
pub fn not_found_message(filename: &str, tried: &[Tried]) -> String {
    if tried.is_empty() {
        return "not found: there was nowhere to look".into();
    }
    let list: Vec<String> = tried
        .iter()
        .enumerate()
        .map(|(i, (r, p))| format!("{}. {} ({})", i + 1, p.display(), r.label()))
        .collect();
    let hint = if filename.starts_with("package://") {
        "; give the folder that holds the package with [robot] package_paths, --package-path, ROS_PACKAGE_PATH or AMENT_PREFIX_PATH"
    } else {
        ""
    };
    format!("not found; tried, in order: {}{hint}", list.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(p: &Path) {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"x").unwrap();
    }

    fn bare(urdf_dir: &Path) -> MeshResolver {
        MeshResolver {
            urdf_dir: urdf_dir.to_path_buf(),
            ..Default::default()
        }
    }

    #[test]
    fn every_route_in_order() {
        let t = std::env::temp_dir().join(format!("pg-resolve-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&t);
        // a package folder whose name differs from the package (named by package.xml)
        let pkg = t.join("ws/src/desc_folder");
        std::fs::create_dir_all(&pkg).unwrap();
        std::fs::write(
            pkg.join("package.xml"),
            "<package format=\"3\"><name>my_desc</name></package>",
        )
        .unwrap();
        touch(&pkg.join("meshes/a.stl"));
        let urdf_dir = pkg.join("urdf");
        std::fs::create_dir_all(&urdf_dir).unwrap();
        let r = bare(&urdf_dir);
        let (p, route) = r
            .resolve_with_route("package://my_desc/meshes/a.stl")
            .unwrap();
        assert_eq!(route, Route::Upward);
        assert_eq!(p, std::fs::canonicalize(&pkg).unwrap().join("meshes/a.stl"));

        // a folder beside the URDF named as the "package" (pybullet's package://meshes/...)
        touch(&t.join("bullet/meshes/collision/l0.obj"));
        let r = bare(&t.join("bullet"));
        let (_, route) = r
            .resolve_with_route("package://meshes/collision/l0.obj")
            .unwrap();
        assert_eq!(route, Route::Upward);

        // package_paths beat ROS_PACKAGE_PATH, which beats AMENT_PREFIX_PATH
        touch(&t.join("pp/thing/m.stl"));
        touch(&t.join("ros/thing/m.stl"));
        touch(&t.join("ament/share/thing/m.stl"));
        let mut r = bare(&t);
        r.ament_prefixes = vec![t.join("ament")];
        assert_eq!(
            r.resolve_with_route("package://thing/m.stl").unwrap().1,
            Route::AmentPrefixPath
        );
        r.ros_package_path = vec![t.join("ros")];
        assert_eq!(
            r.resolve_with_route("package://thing/m.stl").unwrap(),
            (t.join("ros/thing/m.stl"), Route::RosPackagePath)
        );
        r.package_paths = vec![t.join("pp")];
        assert_eq!(
            r.resolve_with_route("package://thing/m.stl").unwrap(),
            (t.join("pp/thing/m.stl"), Route::PackagePaths)
        );
        // a package path that is the package itself
        r.package_paths = vec![t.join("pp/thing")];
        assert_eq!(
            r.resolve_with_route("package://thing/m.stl").unwrap().0,
            t.join("pp/thing/m.stl")
        );

        // file:// and relative paths
        assert_eq!(
            r.resolve_with_route(&format!("file://{}", t.join("pp/thing/m.stl").display()))
                .unwrap()
                .1,
            Route::FileUri
        );
        assert_eq!(
            r.resolve_with_route("pp/thing/m.stl").unwrap(),
            (t.join("pp/thing/m.stl"), Route::Relative)
        );

        // not found: every place tried, in order, with its route
        let tried = r.resolve("package://ghost/x.stl").unwrap_err();
        let routes: Vec<Route> = tried.iter().map(|t| t.0).collect();
        let first = |x| routes.iter().position(|r| *r == x).unwrap();
        assert!(first(Route::PackagePaths) < first(Route::RosPackagePath));
        assert!(first(Route::RosPackagePath) < first(Route::AmentPrefixPath));
        assert!(first(Route::AmentPrefixPath) < first(Route::Upward));
        let m = not_found_message("package://ghost/x.stl", &tried);
        assert!(
            m.contains("1. ") && m.contains("ROS_PACKAGE_PATH") && m.contains("ghost"),
            "{m}"
        );
        let _ = std::fs::remove_dir_all(&t);
    }
}
