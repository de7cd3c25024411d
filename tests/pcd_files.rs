//! PCD files written by another tool (pypcd4, whose LZF is liblzf's): `binary_compressed`
//! reads the same points and normals as `binary` and `ascii` of the same cloud, and a
//! truncated or corrupted compressed file is refused with a reason.

use std::path::{Path, PathBuf};
use std::process::Command;

use postgrasp::geometry::{read_cloud, read_cloud_normals};

/// A depth-camera-like cloud (a 60 x 50 grid over a bumpy surface, mm steps) with its
/// normals and an intensity byte, saved by pypcd4 as ascii, binary and binary_compressed
/// in `dir`; `false` when pypcd4 is not installed (and CI does not require it).
fn write_with_pypcd4(dir: &Path) -> bool {
    let script = r#"
import sys, numpy as np
from pypcd4 import PointCloud, Encoding
u, v = np.meshgrid(np.arange(60), np.arange(50))
x = (u.ravel() * 0.004 - 0.12).astype(np.float32)
y = (v.ravel() * 0.004 - 0.10).astype(np.float32)
z = np.round(0.6 + 0.02 * np.sin(8 * x) * np.cos(6 * y), 3).astype(np.float32)
n = np.stack([-0.16 * np.cos(8 * x) * np.cos(6 * y), 0.12 * np.sin(8 * x) * np.sin(6 * y), np.ones_like(x)], 1)
n = (n / np.linalg.norm(n, axis=1, keepdims=True)).astype(np.float32)
i = (u.ravel() % 7).astype(np.uint8)
pc = PointCloud.from_points([x, y, z, i, n[:, 0], n[:, 1], n[:, 2]],
    ["x", "y", "z", "intensity", "normal_x", "normal_y", "normal_z"],
    [np.float32, np.float32, np.float32, np.uint8, np.float32, np.float32, np.float32])
d = sys.argv[1]
for enc, name in [(Encoding.ASCII, "a"), (Encoding.BINARY, "b"), (Encoding.BINARY_COMPRESSED, "c")]:
    pc.save(d + "/" + name + ".pcd", encoding=enc)
np.save(d + "/xyz.npy", np.stack([x, y, z], 1).astype(np.float64))
"#;
    let ok = Command::new("python3")
        .args(["-c", script, dir.to_str().unwrap()])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var("POSTGRASP_REQUIRE_THIRD_PARTY").as_deref() != Ok("1"),
            "pypcd4 is not installed (python3 -m pip install pypcd4==1.5.1)"
        );
        eprintln!("skipped: pypcd4 is not installed");
    }
    ok
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("postgrasp-pcd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn binary_compressed_reads_as_binary_and_ascii_do() {
    let d = scratch("equal");
    if !write_with_pypcd4(&d) {
        return;
    }
    let head = std::fs::read(d.join("c.pcd")).unwrap();
    assert!(
        String::from_utf8_lossy(&head[..300.min(head.len())]).contains("DATA binary_compressed"),
        "pypcd4 wrote no compressed file"
    );
    let c = read_cloud_normals(&d.join("c.pcd")).unwrap();
    let b = read_cloud_normals(&d.join("b.pcd")).unwrap();
    assert_eq!(c.points.len(), 3000);
    assert_eq!(c.points, b.points, "compressed and binary points differ");
    assert_eq!(c.normals, b.normals, "compressed and binary normals differ");
    // ascii holds the same floats, printed
    let a = read_cloud(&d.join("a.pcd")).unwrap();
    let worst = a
        .iter()
        .zip(&c.points)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0f64, f64::max);
    assert!(worst < 1e-6, "ascii differs by {worst}");
    // the points are the ones written, in order (not sorted, not a field shifted)
    let xyz = std::fs::read(d.join("xyz.npy")).unwrap();
    let want: Vec<f64> = npyz::NpyFile::new(&xyz[..]).unwrap().into_vec().unwrap();
    for (k, p) in c.points.iter().enumerate() {
        for a in 0..3 {
            assert!((p[a] - want[3 * k + a]).abs() < 1e-7, "point {k}");
        }
    }
    // a reading that took the columns as rows is caught: binary is not the file read as
    // if its data were packed records
    let mut wrong = head.clone();
    let at = find(&wrong, b"DATA binary_compressed\n").unwrap();
    wrong.splice(at..at + 23, b"DATA binary\n".iter().copied());
    std::fs::write(d.join("wrong.pcd"), &wrong).unwrap();
    match read_cloud(&d.join("wrong.pcd")) {
        Ok(p) => assert_ne!(p, c.points),
        Err(e) => assert!(e.contains("truncated"), "{e}"),
    }
    let _ = std::fs::remove_dir_all(&d);
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

#[test]
fn truncated_or_corrupted_compressed_files_are_refused() {
    let d = scratch("bad");
    if !write_with_pypcd4(&d) {
        return;
    }
    let good = std::fs::read(d.join("c.pcd")).unwrap();
    let body = find(&good, b"DATA binary_compressed\n").unwrap() + 23;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("cut.pcd", good[..good.len() - 100].to_vec(), "truncated"),
        ("nosizes.pcd", good[..body + 3].to_vec(), "no sizes"),
        (
            "size.pcd",
            {
                // the uncompressed size no longer matches POINTS x the record
                let mut b = good.clone();
                b[body + 4] ^= 0x10;
                b
            },
            "unpacks to",
        ),
        (
            "flip.pcd",
            {
                // a back reference pointing before the start of the output
                let mut b = good.clone();
                b[body + 8..body + 40].fill(0xff);
                b
            },
            "LZF",
        ),
    ];
    for (name, bytes, want) in cases {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = read_cloud(&p).expect_err(name);
        assert!(e.contains(want), "{name}: {e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
