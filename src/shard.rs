//! Sweeps of many scenes split across machines: a manifest of scene paths, shard
//! `I/N` of it (every N-th scene from the I-th, 0-based: Slurm job arrays and
//! Kubernetes Indexed Jobs), and one output file per scene named after it, so a rerun
//! skips what is done.

use std::path::{Component, Path, PathBuf};

use crate::error::{Error, Result};

/// Shard `index` of `count` (`index < count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// `I/N`, 0-based: `0/4` .. `3/4`.
    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("'{s}' is not I/N (shard I of N, 0-based: 0/4)"))?;
        let num = |x: &str, what: &str| {
            x.trim()
                .parse::<i64>()
                .map_err(|_| format!("'{x}' in '{s}' is not a whole number ({what})"))
        };
        let (i, n) = (num(i, "I")?, num(n, "N")?);
        if n < 1 {
            return Err(format!("'{s}': N must be at least 1"));
        }
        if i < 0 || i >= n {
            return Err(format!("'{s}': I must lie in 0..{n} (0-based)"));
        }
        Ok(Shard {
            index: i as usize,
            count: n as usize,
        })
    }
}

/// The scene paths of a manifest: one a line, `#` comments and blank lines skipped,
/// relative paths taken from the manifest's folder. Errors name the line.
pub fn read_manifest(path: &Path) -> Result<Vec<PathBuf>> {
    let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let p = Path::new(line);
        if p.extension().is_none_or(|e| e != "toml") {
            return Err(Error::Invalid(format!(
                "{} line {}: '{line}' is not a scene file (.toml)",
                path.display(),
                k + 1
            )));
        }
        out.push(if p.is_absolute() {
            p.to_path_buf()
        } else {
            dir.join(p)
        });
    }
    if out.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: the manifest names no scene",
            path.display()
        )));
    }
    Ok(out)
}

/// The scenes of `shard`: every `count`-th from the `index`-th, in manifest order.
pub fn select<T: Clone>(all: &[T], shard: Shard) -> Vec<T> {
    all.iter()
        .skip(shard.index)
        .step_by(shard.count)
        .cloned()
        .collect()
}

/// The output names of every scene of a manifest, in order; an error naming both scenes
/// where two different scenes would write one file (`x/y.toml` and `x__y.toml`), found
/// before anything is swept. A scene listed twice is one scene.
pub fn output_names(root: &Path, scenes: &[PathBuf]) -> Result<Vec<String>> {
    let mut seen: std::collections::HashMap<String, &Path> = std::collections::HashMap::new();
    let mut out = Vec::with_capacity(scenes.len());
    for s in scenes {
        let name = output_name(root, s);
        if let Some(prev) = seen.get(&name)
            && *prev != s.as_path()
        {
            return Err(Error::Invalid(format!(
                "the manifest's scenes '{}' and '{}' would both write '{name}': rename one",
                prev.display(),
                s.display()
            )));
        }
        seen.insert(name.clone(), s);
        out.push(name);
    }
    Ok(out)
}

/// The output file of a scene: its path relative to `root` (or its whole path), the
/// folders joined by `__`, `.json` for `.toml` (`shelves/a.toml` -> `shelves__a.json`):
/// distinct scenes get distinct names.
pub fn output_name(root: &Path, scene: &Path) -> String {
    let rel = scene.strip_prefix(root).unwrap_or(scene);
    let parts: Vec<String> = rel
        .with_extension("")
        .components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            Component::ParentDir => Some("..".into()),
            _ => None,
        })
        .collect();
    format!("{}.json", parts.join("__"))
}
