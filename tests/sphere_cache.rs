//! The sphere fit is cached on disk by hull content and parameters, and a damaged
//! cache file only costs a refit (its own test binary: it sets POSTGRASP_CACHE_DIR).

use postgrasp::geometry::ConvexHull;
use postgrasp::robot::{SphereFitParams, fit_hull, fit_hull_cached};

#[test]
fn fits_are_cached_on_disk_and_a_damaged_cache_is_refit() {
    let dir = std::env::temp_dir().join(format!("postgrasp-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // SAFETY: this test binary has this one test; nothing else reads the environment.
    unsafe { std::env::set_var("POSTGRASP_CACHE_DIR", &dir) };
    let pts: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [
                if i & 1 == 0 { -0.05 } else { 0.05 },
                if i & 2 == 0 { -0.03 } else { 0.03 },
                if i & 4 == 0 { 0.0 } else { 0.2 },
            ]
        })
        .collect();
    let hull = ConvexHull::from_points(&pts).unwrap();
    let params = SphereFitParams::default();
    let fresh = fit_hull(&hull, &params).unwrap();
    assert!(fresh.overshoot <= params.tolerance + 1e-12);
    let cached = fit_hull_cached(&hull, &params).unwrap();
    assert_eq!(cached, fresh, "deterministic");
    let files: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(files.len(), 1, "one cache file");
    let file = files[0].as_ref().unwrap().path();
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("\"spheres\""));
    // another tolerance is another entry
    let looser = SphereFitParams {
        tolerance: 0.02,
        ..params
    };
    let l = fit_hull_cached(&hull, &looser).unwrap();
    assert!(l.spheres.len() <= fresh.spheres.len());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
    // a damaged file is ignored (the in-memory copy aside, a new process refits)
    std::fs::write(&file, "{ not json").unwrap();
    assert_eq!(fit_hull(&hull, &params).unwrap(), fresh);
    // a hull far too big for its tolerance is an error, not a memory blow-up
    let huge: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| [p[0] * 400.0, p[1] * 400.0, p[2] * 100.0])
        .collect();
    let e = fit_hull(&ConvexHull::from_points(&huge).unwrap(), &params).unwrap_err();
    assert!(e.contains("raise body_points.tolerance"), "{e}");
}
