//! The robot postgrasp ships (the Panda: its URDF and the maker's collision hulls),
//! built into the binary so that an installed `postgrasp` or wheel needs no source
//! tree. On first use it is written to the cache folder (the one the sphere fits use,
//! else the system's temporary folder), once per content, and read from there as any
//! URDF is.

use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The bundled Panda's base, tip (the TCP between the fingers) and hand links.
pub const PANDA_BASE: &str = "panda_link0";
pub const PANDA_TIP: &str = "panda_hand_tcp";

/// `(path relative to the robot's folder, bytes)` of every file of the bundled Panda.
const PANDA_FILES: &[(&str, &[u8])] = &[
    (
        "panda.urdf",
        include_bytes!("../../assets/robots/panda/panda.urdf"),
    ),
    (
        "meshes/collision/hand.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/hand.stl"),
    ),
    (
        "meshes/collision/link0.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link0.stl"),
    ),
    (
        "meshes/collision/link1.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link1.stl"),
    ),
    (
        "meshes/collision/link2.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link2.stl"),
    ),
    (
        "meshes/collision/link3.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link3.stl"),
    ),
    (
        "meshes/collision/link4.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link4.stl"),
    ),
    (
        "meshes/collision/link5.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link5.stl"),
    ),
    (
        "meshes/collision/link6.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link6.stl"),
    ),
    (
        "meshes/collision/link7.stl",
        include_bytes!("../../assets/robots/panda/meshes/collision/link7.stl"),
    ),
];

/// FNV-1a over the files' names and bytes: the folder's name, so that a changed
/// bundle never reads an older copy.
fn content_key(files: &[(&str, &[u8])]) -> u64 {
    struct Fnv(u64);
    impl Hasher for Fnv {
        fn finish(&self) -> u64 {
            self.0
        }
        fn write(&mut self, bytes: &[u8]) {
            for b in bytes {
                self.0 = (self.0 ^ *b as u64).wrapping_mul(0x100_0000_01b3);
            }
        }
    }
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for (name, bytes) in files {
        name.hash(&mut h);
        bytes.hash(&mut h);
    }
    h.finish()
}

/// True when `dir` holds every file with its bytes.
fn complete(dir: &Path, files: &[(&str, &[u8])]) -> bool {
    files
        .iter()
        .all(|(name, bytes)| std::fs::read(dir.join(name)).is_ok_and(|b| b == *bytes))
}

/// Write `files` under `root/NAME-KEY` (into a private folder first, then renamed, so
/// that a reader never sees half of it) and return that folder.
fn materialise(root: &Path, name: &str, files: &[(&str, &[u8])]) -> Result<PathBuf> {
    let dir = root.join(format!("{name}-{:016x}", content_key(files)));
    if complete(&dir, files) {
        return Ok(dir);
    }
    let io = |path: &Path, cause: std::io::Error| Error::Io {
        path: path.to_path_buf(),
        cause,
    };
    std::fs::create_dir_all(root).map_err(|e| io(root, e))?;
    let tmp = root.join(format!(
        ".{name}-{}-{:x}",
        std::process::id(),
        rand_suffix()
    ));
    for (file, bytes) in files {
        let p = tmp.join(file);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io(parent, e))?;
        }
        std::fs::write(&p, bytes).map_err(|e| io(&p, e))?;
    }
    if dir.exists() {
        // an incomplete or damaged copy: replace it
        let _ = std::fs::remove_dir_all(&dir);
    }
    match std::fs::rename(&tmp, &dir) {
        Ok(()) => Ok(dir),
        // another process put it there first
        Err(_) if complete(&dir, files) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Ok(dir)
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(io(&dir, e))
        }
    }
}

fn rand_suffix() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos() as u64)
        .unwrap_or(0)
}

/// Where bundled robots are written: `<cache>/bundled`, or a folder in the system's
/// temporary folder when the cache is off or has no home.
fn bundled_root() -> PathBuf {
    match super::spheres::cache_dir() {
        Some(c) => c.join("bundled"),
        None => std::env::temp_dir().join(format!(
            "postgrasp-bundled-{}",
            std::env::var("USER").unwrap_or_default()
        )),
    }
}

/// The bundled Panda's URDF, as a file (its meshes beside it).
pub fn panda_urdf() -> Result<PathBuf> {
    Ok(materialise(&bundled_root(), "panda", PANDA_FILES)?.join("panda.urdf"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundle_is_the_shipped_asset_and_is_written_once_whole() {
        let root = std::env::temp_dir().join(format!("pg-bundled-test-{}", std::process::id()));
        let dir = materialise(&root, "panda", PANDA_FILES).unwrap();
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda");
        for (name, _) in PANDA_FILES {
            assert_eq!(
                std::fs::read(dir.join(name)).unwrap(),
                std::fs::read(shipped.join(name)).unwrap(),
                "{name}"
            );
        }
        // every collision mesh the URDF names is in the bundle
        let urdf = std::fs::read_to_string(shipped.join("panda.urdf")).unwrap();
        let mut meshes = 0;
        for part in urdf.split("<collision>").skip(1) {
            let part = &part[..part.find("</collision>").unwrap()];
            if let Some(f) = part.split("filename=\"").nth(1) {
                let f = &f[..f.find('"').unwrap()];
                assert!(PANDA_FILES.iter().any(|(n, _)| *n == f), "{f}");
                meshes += 1;
            }
        }
        assert_eq!(meshes, PANDA_FILES.len() - 1);
        // a damaged copy is replaced; a whole one is kept as it is
        std::fs::write(dir.join("meshes/collision/link3.stl"), b"cut").unwrap();
        assert!(!complete(&dir, PANDA_FILES));
        let again = materialise(&root, "panda", PANDA_FILES).unwrap();
        assert_eq!(again, dir);
        assert!(complete(&dir, PANDA_FILES));
        let c = crate::robot::Chain::from_urdf_file(&dir.join("panda.urdf"), PANDA_BASE, PANDA_TIP)
            .unwrap();
        assert_eq!(c.dof(), 7);
        let _ = std::fs::remove_dir_all(&root);
    }
}
