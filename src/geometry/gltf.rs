//! glTF 2.0 meshes (`.gltf` with its buffers, `.glb`), read with the `gltf` crate: the
//! triangles of every mesh the default scene places, through the nodes' transforms,
//! then turned from glTF's Y up to the URDF's Z up (as a COLLADA `Y_UP` document is).

use std::path::Path;

use base64::Engine;
use nalgebra::Matrix4;

use super::collada::{UpAxis, to_z_up};
use super::mesh::{MAX_MESH_TRIANGLES, TriMesh};

/// The bytes of each buffer of the document: the GLB's binary chunk, a `data:` URI or
/// a file beside `path`.
fn buffers(doc: &gltf::Gltf, path: &Path) -> Result<Vec<Vec<u8>>, String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    doc.buffers()
        .map(|b| {
            let data = match b.source() {
                gltf::buffer::Source::Bin => doc.blob.clone().ok_or_else(|| {
                    format!(
                        "buffer {} is the GLB's binary chunk, which the file lacks",
                        b.index()
                    )
                })?,
                gltf::buffer::Source::Uri(uri) => {
                    if let Some(rest) = uri.strip_prefix("data:") {
                        let (_, b64) = rest.split_once(";base64,").ok_or_else(|| {
                            format!("buffer {}: a data URI that is not base64", b.index())
                        })?;
                        base64::engine::general_purpose::STANDARD
                            .decode(b64)
                            .map_err(|e| format!("buffer {}: base64: {e}", b.index()))?
                    } else {
                        if uri.contains("://") {
                            return Err(format!(
                                "buffer {}: '{uri}' is not a file beside the glTF",
                                b.index()
                            ));
                        }
                        let p = dir.join(uri);
                        super::mesh::read_regular_file(&p)
                            .map_err(|e| format!("buffer {} '{}': {e}", b.index(), p.display()))?
                    }
                }
            };
            if data.len() < b.length() {
                return Err(format!(
                    "buffer {} holds {} bytes, the document says {}",
                    b.index(),
                    data.len(),
                    b.length()
                ));
            }
            Ok(data)
        })
        .collect()
}

/// Every triangle the default scene (or the first) places (m, Z up). Errors name what
/// is wrong; the caller adds the file.
pub fn read_gltf(path: &Path) -> Result<TriMesh, String> {
    let bytes = super::mesh::read_regular_file(path)?;
    let doc =
        gltf::Gltf::from_slice(&bytes).map_err(|e| format!("not a readable glTF file: {e}"))?;
    let data = buffers(&doc, path)?;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or("the glTF has no scene")?;
    let mut out = TriMesh::default();
    let mut stack: Vec<(gltf::Node, Matrix4<f64>, usize)> =
        scene.nodes().map(|n| (n, Matrix4::identity(), 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > 256 {
            return Err("the node tree is deeper than 256 (a cycle?)".into());
        }
        let m = node.transform().matrix();
        let local = Matrix4::from_fn(|r, c| m[c][r] as f64);
        let world = parent * local;
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let what = || format!("mesh {} primitive {}", mesh.index(), prim.index());
                if matches!(
                    prim.mode(),
                    gltf::mesh::Mode::Points
                        | gltf::mesh::Mode::Lines
                        | gltf::mesh::Mode::LineLoop
                        | gltf::mesh::Mode::LineStrip
                ) {
                    // points and lines bound no surface
                    continue;
                }
                let reader = prim.reader(|b| data.get(b.index()).map(|v| v.as_slice()));
                let positions: Vec<[f64; 3]> = reader
                    .read_positions()
                    .ok_or_else(|| format!("{}: no POSITION attribute", what()))?
                    .map(|p| {
                        let v = world
                            * nalgebra::Vector4::new(p[0] as f64, p[1] as f64, p[2] as f64, 1.0);
                        to_z_up(UpAxis::Y, [v.x, v.y, v.z])
                    })
                    .collect();
                let n = positions.len() as u32;
                let indices: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..n).collect(),
                };
                let base = out.vertices.len() as u32;
                let tri = |a: u32, b: u32, c: u32| -> Result<[u32; 3], String> {
                    if a.max(b).max(c) >= n {
                        return Err(format!("{}: an index past its {n} vertices", what()));
                    }
                    Ok([base + a, base + b, base + c])
                };
                match prim.mode() {
                    gltf::mesh::Mode::Triangles => {
                        for t in indices.chunks_exact(3) {
                            out.triangles.push(tri(t[0], t[1], t[2])?);
                        }
                    }
                    gltf::mesh::Mode::TriangleStrip => {
                        for k in 2..indices.len() {
                            let (a, b, c) = (indices[k - 2], indices[k - 1], indices[k]);
                            out.triangles.push(if k % 2 == 0 {
                                tri(a, b, c)?
                            } else {
                                tri(b, a, c)?
                            });
                        }
                    }
                    gltf::mesh::Mode::TriangleFan => {
                        for k in 2..indices.len() {
                            out.triangles
                                .push(tri(indices[0], indices[k - 1], indices[k])?);
                        }
                    }
                    _ => {}
                }
                out.vertices.extend(positions);
                if out.triangles.len() > MAX_MESH_TRIANGLES {
                    return Err(format!(
                        "more than {MAX_MESH_TRIANGLES} triangles: a mesh takes at most that"
                    ));
                }
            }
        }
        for c in node.children() {
            stack.push((c, world, depth + 1));
        }
    }
    Ok(out)
}
