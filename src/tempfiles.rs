//! Temporary files a run is writing (a whole-file write before its rename, a picture
//! drawn under a temporary name), so that an interrupted run removes them: SIGINT or
//! SIGTERM leaves no temporary file and no half output behind, and earlier outputs
//! stay as they were.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

static OPEN: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// A temporary file being written: registered while it lives, so that an interrupted
/// run removes it. Dropping it forgets the path (the file was renamed
/// into place, or removed).
pub struct TempPath {
    path: PathBuf,
}

impl TempPath {
    /// Register `path`, about to be created.
    pub fn new(path: PathBuf) -> Self {
        if let Ok(mut v) = OPEN.lock() {
            v.push(path.clone());
        }
        Self { path }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if let Ok(mut v) = OPEN.lock()
            && let Some(i) = v.iter().rposition(|p| *p == self.path)
        {
            v.swap_remove(i);
        }
    }
}

/// Remove `paths` (the registered temporary files); how many were there.
fn remove(paths: &[PathBuf]) -> usize {
    paths
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count()
}

/// Remove the temporary files on SIGINT or SIGTERM and exit with 128 + the signal
/// (130, 143), as shells expect. Call once, early in `main`.
#[cfg(unix)]
pub fn clean_up_on_signals() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                // the registry stays locked until the exit: a write starting now
                // cannot register a file that would then be left behind
                let open = OPEN.lock().unwrap_or_else(|p| p.into_inner());
                remove(&open);
                std::process::exit(128 + sig);
            }
        })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registered_files_are_removed_and_dropped_ones_forgotten() {
        let dir = std::env::temp_dir().join(format!("pg-tempfiles-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let kept = dir.join("kept");
        std::fs::write(&kept, b"done").unwrap();
        {
            // renamed into place: forgotten
            let t = TempPath::new(dir.join(".kept.tmp"));
            std::fs::write(t.path(), b"x").unwrap();
            std::fs::rename(t.path(), &kept).unwrap();
        }
        let open = TempPath::new(dir.join(".half.tmp"));
        std::fs::write(open.path(), b"half").unwrap();
        assert!(
            OPEN.lock()
                .unwrap()
                .iter()
                .all(|p| !p.ends_with(".kept.tmp"))
        );
        // what an interrupted run does (without the exit)
        assert!(remove(&OPEN.lock().unwrap()) >= 1);
        assert!(!open.path().exists());
        assert_eq!(std::fs::read(&kept).unwrap(), b"x");
        std::mem::forget(open);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
