//! Writes the Panda's collision hulls, `assets/robots/panda/meshes/collision/*.stl`
//! (binary STL, link frames, metres), from the maker's collision-mesh vertices in
//! `../shared/reference/panda_link_surface_points.json` (example-robot-data 6.0.0, the
//! Franka description's `meshes/collision/*.stl`, Apache-2.0): the convex hull of each
//! link's vertices, which is what the collision truth measures against.
//!
//!     cargo run --release --example panda_hulls [-- REFERENCE.json OUT_DIR]

use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reference = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("tests/reference/panda_link_surface_points.json"));
    let out = args
        .get(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("assets/robots/panda/meshes/collision"));
    let text = std::fs::read_to_string(&reference)?;
    let json: serde_json::Value = serde_json::from_str(&text)?;
    let links = json["links"]
        .as_object()
        .ok_or_else(|| anyhow::anyhow!("{}: no 'links' object", reference.display()))?;
    std::fs::create_dir_all(&out)?;
    for (link, v) in links {
        // the fingers are boxes in the maker's URDF: they stay boxes
        if link.contains("finger") {
            continue;
        }
        let pts: Vec<[f64; 3]> = v["points"]
            .as_array()
            .ok_or_else(|| anyhow::anyhow!("{link}: no points"))?
            .iter()
            .map(|p| {
                let a = p.as_array().cloned().unwrap_or_default();
                let f = |i: usize| a.get(i).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
                [f(0), f(1), f(2)]
            })
            .collect();
        let hull = postgrasp::geometry::ConvexHull::from_points(&pts)
            .map_err(|e| anyhow::anyhow!("{link}: {e}"))?;
        let tris: Vec<stl_io::Triangle> = hull
            .triangles
            .iter()
            .map(|t| {
                let p = |i: u32| {
                    let v = hull.vertices[i as usize];
                    stl_io::Vertex::new([v.x as f32, v.y as f32, v.z as f32])
                };
                let (a, b, c) = (
                    hull.vertices[t[0] as usize],
                    hull.vertices[t[1] as usize],
                    hull.vertices[t[2] as usize],
                );
                let n = (b - a).cross(&(c - a)).normalize();
                stl_io::Triangle {
                    normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                    vertices: [p(t[0]), p(t[1]), p(t[2])],
                }
            })
            .collect();
        let name = link.trim_start_matches("panda_");
        let file = out.join(format!("{name}.stl"));
        let mut f = std::fs::File::create(&file)?;
        stl_io::write_stl(&mut f, tris.iter())?;
        println!(
            "{}: {} vertices, {} triangles",
            file.display(),
            hull.vertices.len(),
            hull.triangles.len()
        );
    }
    Ok(())
}
