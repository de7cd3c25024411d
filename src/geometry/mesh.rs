//! Mesh files (STL binary and ASCII, OBJ, PLY, COLLADA, glTF) read into vertices and
//! triangles.

use std::path::Path;

/// `Ok` for a regular file; a folder, a FIFO or a device is refused by its type, so no
/// read blocks on it.
pub fn regular_file(path: &Path) -> Result<(), String> {
    let meta = std::fs::metadata(path)
        .map_err(|e| format!("cannot open: {}", crate::error::os_message(&e)))?;
    if meta.is_file() {
        Ok(())
    } else if meta.is_dir() {
        Err("is a folder, not a file".into())
    } else {
        Err("is not a regular file (a pipe, socket or device)".into())
    }
}

/// The bytes of a regular file, read once; a folder, a FIFO or a device is refused by
/// its type before anything is read from it.
pub fn read_regular_file(path: &Path) -> Result<Vec<u8>, String> {
    regular_file(path)?;
    std::fs::read(path).map_err(|e| format!("cannot read: {}", crate::error::os_message(&e)))
}

/// The vertices of a mesh file (m, after `scale`), by extension: `.stl` (binary or
/// ASCII), `.obj`, `.dae` (COLLADA, its unit and up axis applied) or `.gltf`/`.glb`
/// (turned to Z up). Errors name the problem; the caller adds the link.
pub fn read_mesh_vertices(path: &Path, scale: [f64; 3]) -> Result<Vec<[f64; 3]>, String> {
    regular_file(path)?;
    let ext = extension(path);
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
        "dae" => super::collada::read_collada(path)?.vertices,
        "gltf" | "glb" => super::gltf::read_gltf(path)?.vertices,
        other => {
            return Err(format!(
                "unknown mesh format '.{other}' (STL, OBJ, COLLADA .dae and glTF .gltf/.glb are read)"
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

/// A file's extension, lower case ("" for none).
pub fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

/// A file opened for buffered reading; the error says why it cannot be.
pub fn open_buffered(path: &Path) -> Result<std::io::BufReader<std::fs::File>, String> {
    std::fs::File::open(path)
        .map(std::io::BufReader::new)
        .map_err(|e| format!("cannot open: {}", crate::error::os_message(&e)))
}

/// A triangle mesh (m): vertices and triangles indexing them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Most triangles read from one mesh file.
pub const MAX_MESH_TRIANGLES: usize = 2_000_000;

/// A triangle mesh from a file, by extension: `.stl` (binary or ASCII), `.obj`, `.ply`
/// (ASCII or binary, a `vertex` element with x, y, z and a `face` element of index
/// lists, polygons fanned into triangles), `.dae` (COLLADA, its unit and up axis
/// applied), `.gltf`/`.glb` (glTF 2.0, turned from Y up to Z up); each coordinate times `scale`. Errors name
/// what is wrong; the caller adds the file.
pub fn read_trimesh(path: &Path, scale: f64) -> Result<TriMesh, String> {
    regular_file(path)?;
    let ext = extension(path);
    let mut mesh = match ext.as_str() {
        "stl" => {
            let mut f = open_buffered(path)?;
            let m =
                stl_io::read_stl(&mut f).map_err(|e| format!("not a readable STL file: {e}"))?;
            TriMesh {
                vertices: m
                    .vertices
                    .iter()
                    .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
                    .collect(),
                triangles: m
                    .faces
                    .iter()
                    .map(|f| f.vertices.map(|i| i as u32))
                    .collect(),
            }
        }
        "obj" => {
            let (models, _) = tobj::load_obj(
                path,
                &tobj::LoadOptions {
                    triangulate: true,
                    single_index: true,
                    ignore_points: true,
                    ignore_lines: true,
                },
            )
            .map_err(|e| format!("not a readable OBJ file: {e}"))?;
            let mut out = TriMesh::default();
            for m in &models {
                let base = out.vertices.len() as u32;
                out.vertices.extend(
                    m.mesh
                        .positions
                        .chunks_exact(3)
                        .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]),
                );
                out.triangles.extend(
                    m.mesh
                        .indices
                        .chunks_exact(3)
                        .map(|t| [base + t[0], base + t[1], base + t[2]]),
                );
            }
            out
        }
        "ply" => {
            let ply = read_ply(path)?;
            let vertices = ply_vertices(&ply)?;
            let mut triangles = Vec::new();
            let faces = ply.payload.get("face").map(|v| v.as_slice()).unwrap_or(&[]);
            for (k, f) in faces.iter().enumerate() {
                let idx = f
                    .get("vertex_indices")
                    .or_else(|| f.get("vertex_index"))
                    .and_then(ply_list)
                    .ok_or_else(|| format!("face {k} has no vertex_indices list"))?;
                if idx.len() < 3 {
                    return Err(format!("face {k} has {} vertices (at least 3)", idx.len()));
                }
                for w in 1..idx.len() - 1 {
                    triangles.push([idx[0], idx[w], idx[w + 1]]);
                }
            }
            TriMesh {
                vertices,
                triangles,
            }
        }
        "dae" => super::collada::read_collada(path)?,
        "gltf" | "glb" => super::gltf::read_gltf(path)?,
        other => {
            return Err(format!(
                "unknown mesh format '.{other}' (STL, OBJ, PLY, COLLADA .dae and glTF .gltf/.glb are read)"
            ));
        }
    };
    if mesh.triangles.is_empty() {
        return Err("the mesh has no triangles".into());
    }
    if mesh.triangles.len() > MAX_MESH_TRIANGLES {
        return Err(format!(
            "{} triangles: a mesh takes at most {MAX_MESH_TRIANGLES}",
            mesh.triangles.len()
        ));
    }
    let n = mesh.vertices.len() as u32;
    if let Some((k, t)) = mesh
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|i| *i >= n))
    {
        return Err(format!("triangle {k} {t:?} indexes past the {n} vertices"));
    }
    if let Some((k, v)) = mesh
        .vertices
        .iter()
        .enumerate()
        .find(|(_, v)| !v.iter().all(|x| x.is_finite()))
    {
        return Err(format!("vertex {k} {v:?} is not finite"));
    }
    if !(scale.is_finite() && scale > 0.0) {
        return Err(format!("scale {scale} must be a finite number > 0"));
    }
    for v in &mut mesh.vertices {
        *v = v.map(|x| x * scale);
    }
    Ok(mesh)
}

type PlyFile = ply_rs_bw::ply::Ply<ply_rs_bw::ply::DefaultElement>;

fn read_ply(path: &Path) -> Result<PlyFile, String> {
    let mut f = open_buffered(path)?;
    ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new()
        .read_ply(&mut f)
        .map_err(|e| format!("not a readable PLY file: {e}"))
}

fn ply_scalar(p: &ply_rs_bw::ply::Property) -> Option<f64> {
    use ply_rs_bw::ply::Property as P;
    Some(match p {
        P::Char(v) => *v as f64,
        P::UChar(v) => *v as f64,
        P::Short(v) => *v as f64,
        P::UShort(v) => *v as f64,
        P::Int(v) => *v as f64,
        P::UInt(v) => *v as f64,
        P::Float(v) => *v as f64,
        P::Double(v) => *v,
        _ => return None,
    })
}

fn ply_list(p: &ply_rs_bw::ply::Property) -> Option<Vec<u32>> {
    use ply_rs_bw::ply::Property as P;
    let ok = |v: i64| u32::try_from(v).ok();
    match p {
        P::ListChar(v) => v.iter().map(|x| ok(*x as i64)).collect(),
        P::ListUChar(v) => v.iter().map(|x| ok(*x as i64)).collect(),
        P::ListShort(v) => v.iter().map(|x| ok(*x as i64)).collect(),
        P::ListUShort(v) => v.iter().map(|x| ok(*x as i64)).collect(),
        P::ListInt(v) => v.iter().map(|x| ok(*x as i64)).collect(),
        P::ListUInt(v) => Some(v.clone()),
        _ => None,
    }
}

fn ply_vertices(ply: &PlyFile) -> Result<Vec<[f64; 3]>, String> {
    let vs = ply
        .payload
        .get("vertex")
        .ok_or("the PLY file has no 'vertex' element")?;
    ply_triplets(vs, ["x", "y", "z"])
}

/// Three numeric properties of every vertex; errors name the vertex.
fn ply_triplets(
    vs: &[ply_rs_bw::ply::DefaultElement],
    names: [&str; 3],
) -> Result<Vec<[f64; 3]>, String> {
    vs.iter()
        .enumerate()
        .map(|(k, v)| {
            let c = |name: &str| {
                v.get(name)
                    .and_then(ply_scalar)
                    .ok_or_else(|| format!("vertex {k} has no numeric '{name}'"))
            };
            Ok([c(names[0])?, c(names[1])?, c(names[2])?])
        })
        .collect()
}

/// Most points read from one cloud file.
pub const MAX_CLOUD_POINTS: usize = 50_000_000;

/// A point cloud as read: points (m) and, where the file has them, unit normals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cloud {
    pub points: Vec<[f64; 3]>,
    pub normals: Option<Vec<[f64; 3]>>,
}

/// The points of a cloud file (m), by extension: `.ply` (the `vertex` element),
/// `.pcd` (ASCII or binary, fields x y z of type F), `.xyz` / `.txt` (three numbers a
/// line, `#` comments). Errors name the line or point.
pub fn read_cloud(path: &Path) -> Result<Vec<[f64; 3]>, String> {
    read_cloud_normals(path).map(|c| c.points)
}

/// A cloud file with its normals where it has them: PLY `nx ny nz`, PCD `normal_x
/// normal_y normal_z`, XYZ six numbers a line. Normals are made unit; a zero or
/// non-finite normal is an error naming the point.
pub fn read_cloud_normals(path: &Path) -> Result<Cloud, String> {
    regular_file(path)?;
    let ext = extension(path);
    let (pts, normals) = match ext.as_str() {
        "ply" => {
            let ply = read_ply(path)?;
            let pts = ply_vertices(&ply)?;
            let normals = ply_normals(&ply)?;
            (pts, normals)
        }
        "pcd" => read_pcd(path)?,
        "xyz" | "txt" => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read: {}", crate::error::os_message(&e)))?;
            let mut pts = Vec::new();
            let mut normals = Vec::new();
            let mut with_normals: Option<bool> = None;
            for (i, line) in text.lines().enumerate() {
                let line = line.split('#').next().unwrap_or("").trim();
                if line.is_empty() {
                    continue;
                }
                let v: Vec<&str> = line
                    .split(|c: char| c == ',' || c.is_whitespace())
                    .filter(|s| !s.is_empty())
                    .collect();
                if v.len() < 3 {
                    return Err(format!("line {}: '{line}' is not x y z", i + 1));
                }
                let has = *with_normals.get_or_insert(v.len() >= 6);
                if has && v.len() < 6 {
                    return Err(format!(
                        "line {}: '{line}' has no normal (the first point has x y z nx ny nz)",
                        i + 1
                    ));
                }
                let mut p = [0.0; 6];
                let n = if has { 6 } else { 3 };
                for (a, s) in v[..n].iter().enumerate() {
                    p[a] = s
                        .parse::<f64>()
                        .map_err(|_| format!("line {}: '{s}' is not a number", i + 1))?;
                }
                pts.push([p[0], p[1], p[2]]);
                if has {
                    normals.push([p[3], p[4], p[5]]);
                }
                if pts.len() > MAX_CLOUD_POINTS {
                    return Err(format!("more than {MAX_CLOUD_POINTS} points"));
                }
            }
            (pts, with_normals.unwrap_or(false).then_some(normals))
        }
        other => {
            return Err(format!(
                "unknown point-cloud format '.{other}' (PLY, PCD and XYZ are read)"
            ));
        }
    };
    if pts.is_empty() {
        return Err("the cloud has no points".into());
    }
    if pts.len() > MAX_CLOUD_POINTS {
        return Err(format!(
            "{} points: a cloud takes at most {MAX_CLOUD_POINTS}",
            pts.len()
        ));
    }
    if let Some((k, p)) = pts
        .iter()
        .enumerate()
        .find(|(_, p)| !p.iter().all(|x| x.is_finite()))
    {
        return Err(format!("point {k} {p:?} is not finite"));
    }
    let far = crate::math::MAX_COORDINATE;
    if let Some((k, p)) = pts
        .iter()
        .enumerate()
        .find(|(_, p)| p.iter().any(|x| x.abs() > far))
    {
        return Err(format!(
            "point {k} {p:?} is more than {far} m from the origin (wrong units, or a sensor's invalid marker?)"
        ));
    }
    let normals = match normals {
        None => None,
        Some(ns) => {
            let mut out = Vec::with_capacity(ns.len());
            for (k, n) in ns.iter().enumerate() {
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if !(len.is_finite() && len > 1e-12) {
                    return Err(format!("point {k}: normal {n:?} has no direction"));
                }
                out.push(n.map(|x| x / len));
            }
            Some(out)
        }
    };
    Ok(Cloud {
        points: pts,
        normals,
    })
}

fn ply_normals(ply: &PlyFile) -> Result<Option<Vec<[f64; 3]>>, String> {
    let Some(vs) = ply.payload.get("vertex") else {
        return Ok(None);
    };
    if vs.first().is_none_or(|v| !v.contains_key("nx")) {
        return Ok(None);
    }
    ply_triplets(vs, ["nx", "ny", "nz"]).map(Some)
}

/// PCD v0.7: header lines, then `DATA ascii`, `DATA binary` (packed records) or `DATA
/// binary_compressed` (LZF, one field after another, read by the pcd-rs crate).
type PcdCloud = (Vec<[f64; 3]>, Option<Vec<[f64; 3]>>);

fn read_pcd(path: &Path) -> Result<PcdCloud, String> {
    let bytes = read_regular_file(path)?;
    let mut fields: Vec<String> = Vec::new();
    let (mut sizes, mut types, mut counts): (Vec<usize>, Vec<char>, Vec<usize>) =
        (Vec::new(), Vec::new(), Vec::new());
    let mut points: Option<usize> = None;
    let mut at = 0;
    let mut data = None;
    while at < bytes.len() {
        let end = bytes[at..]
            .iter()
            .position(|b| *b == b'\n')
            .map_or(bytes.len(), |e| at + e);
        let line = String::from_utf8_lossy(&bytes[at..end]).trim().to_string();
        at = end + 1;
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut w = line.split_whitespace();
        let key = w.next().unwrap_or("").to_uppercase();
        let rest: Vec<String> = w.map(str::to_string).collect();
        let nums = |what: &str| -> Result<Vec<usize>, String> {
            rest.iter()
                .map(|s| {
                    s.parse::<usize>()
                        .map_err(|_| format!("header {what}: '{s}' is not a count"))
                })
                .collect()
        };
        match key.as_str() {
            "FIELDS" => fields = rest.clone(),
            "SIZE" => sizes = nums("SIZE")?,
            "TYPE" => {
                types = rest
                    .iter()
                    .map(|s| s.chars().next().unwrap_or('?'))
                    .collect()
            }
            "COUNT" => counts = nums("COUNT")?,
            "POINTS" => points = nums("POINTS")?.first().copied(),
            "DATA" => {
                data = Some(rest.first().cloned().unwrap_or_default().to_lowercase());
                break;
            }
            _ => {}
        }
    }
    let data = data.ok_or("no DATA line in the PCD header")?;
    let n = points.ok_or("no POINTS line in the PCD header")?;
    if n > MAX_CLOUD_POINTS {
        return Err(format!(
            "POINTS {n}: a cloud takes at most {MAX_CLOUD_POINTS}"
        ));
    }
    if counts.is_empty() {
        counts = vec![1; fields.len()];
    }
    if sizes.len() != fields.len() || types.len() != fields.len() || counts.len() != fields.len() {
        return Err("FIELDS, SIZE, TYPE and COUNT disagree in length".into());
    }
    if fields.is_empty() {
        return Err("the PCD header names no FIELDS".into());
    }
    for (k, f) in fields.iter().enumerate() {
        if !(1..=4096).contains(&counts[k]) {
            return Err(format!(
                "field '{f}': COUNT {} (each field holds 1 to 4096 values)",
                counts[k]
            ));
        }
        if ![1, 2, 4, 8].contains(&sizes[k]) {
            return Err(format!(
                "field '{f}': SIZE {} (a value is 1, 2, 4 or 8 bytes)",
                sizes[k]
            ));
        }
    }
    let col = |name: &str| {
        fields
            .iter()
            .position(|f| f == name)
            .ok_or(format!("no '{name}' field"))
    };
    let (ix, iy, iz) = (col("x")?, col("y")?, col("z")?);
    let normal_cols = match (col("normal_x"), col("normal_y"), col("normal_z")) {
        (Ok(a), Ok(b), Ok(c)) => Some([a, b, c]),
        _ => None,
    };
    let mut out = Vec::with_capacity(n);
    let mut normals: Vec<[f64; 3]> = Vec::new();
    match data.as_str() {
        "ascii" => {
            // the value index of each field's first element
            let mut first = vec![0; fields.len()];
            for k in 1..fields.len() {
                first[k] = first[k - 1] + counts[k - 1];
            }
            let text = String::from_utf8_lossy(&bytes[at.min(bytes.len())..]);
            for (i, line) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
                if i >= n {
                    break;
                }
                let v: Vec<&str> = line.split_whitespace().collect();
                let get = |k: usize| -> Result<f64, String> {
                    v.get(first[k])
                        .ok_or(format!("point {i}: too few values"))?
                        .parse::<f64>()
                        .map_err(|_| format!("point {i}: '{}' is not a number", v[first[k]]))
                };
                out.push([get(ix)?, get(iy)?, get(iz)?]);
                if let Some([a, b, c]) = normal_cols {
                    normals.push([get(a)?, get(b)?, get(c)?]);
                }
            }
        }
        "binary" => {
            // sizes and counts are bounded above, so a record is at most 8 x 4096 bytes
            // a field: these sums cannot overflow
            let mut off = vec![0; fields.len()];
            for k in 1..fields.len() {
                off[k] = off[k - 1] + sizes[k - 1] * counts[k - 1];
            }
            let rec = off[fields.len() - 1] + sizes[fields.len() - 1] * counts[fields.len() - 1];
            let need = n
                .checked_mul(rec)
                .ok_or(format!("POINTS {n} of {rec} bytes: beyond any file"))?;
            let wanted: Vec<usize> = [ix, iy, iz]
                .into_iter()
                .chain(normal_cols.into_iter().flatten())
                .collect();
            for &k in &wanted {
                if types[k] != 'F' || !(sizes[k] == 4 || sizes[k] == 8) {
                    return Err(format!(
                        "field '{}' is not a float (TYPE F, SIZE 4 or 8)",
                        fields[k]
                    ));
                }
            }
            let body = &bytes[at.min(bytes.len())..];
            if body.len() < need {
                return Err(format!(
                    "binary data holds {} bytes, {n} points of {rec} bytes need {need}: truncated",
                    body.len(),
                ));
            }
            for i in 0..n {
                let r = &body[i * rec..(i + 1) * rec];
                let get = |k: usize| -> f64 {
                    let b = &r[off[k]..off[k] + sizes[k]];
                    if sizes[k] == 4 {
                        f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64
                    } else {
                        f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
                    }
                };
                out.push([get(ix), get(iy), get(iz)]);
                if let Some([a, b, c]) = normal_cols {
                    normals.push([get(a), get(b), get(c)]);
                }
            }
        }
        "binary_compressed" => {
            let (pts, ns) = read_pcd_compressed(&bytes, at, n, &sizes, &counts, normal_cols)?;
            out = pts;
            normals = ns;
        }
        other => {
            return Err(format!(
                "DATA {other} is not read (ascii, binary and binary_compressed are)"
            ));
        }
    }
    if out.len() != n {
        return Err(format!("POINTS says {n}, the data holds {}", out.len()));
    }
    Ok((out, normal_cols.map(|_| normals)))
}

/// Points and their normals (empty where the cloud has none).
type PointsAndNormals = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// The records of a `DATA binary_compressed` PCD: the two sizes after the header checked
/// against the header's points and fields (so nothing larger than the file says is
/// allocated), then decompressed and read by pcd-rs. Returns the points and, where
/// `normal_cols` names the normal fields, the normals (else empty).
fn read_pcd_compressed(
    bytes: &[u8],
    at: usize,
    n: usize,
    sizes: &[usize],
    counts: &[usize],
    normal_cols: Option<[usize; 3]>,
) -> Result<PointsAndNormals, String> {
    let body = &bytes[at.min(bytes.len())..];
    if body.len() < 8 {
        return Err("binary_compressed data has no sizes (the file is truncated)".into());
    }
    let compressed = u32::from_le_bytes([body[0], body[1], body[2], body[3]]) as usize;
    let uncompressed = u32::from_le_bytes([body[4], body[5], body[6], body[7]]) as usize;
    let rec: usize = sizes.iter().zip(counts).map(|(s, c)| s * c).sum();
    let need = n
        .checked_mul(rec)
        .ok_or(format!("POINTS {n} of {rec} bytes: beyond any file"))?;
    if uncompressed != need {
        return Err(format!(
            "binary_compressed data unpacks to {uncompressed} bytes, but {n} points of {rec} bytes are {need}"
        ));
    }
    if body.len() - 8 < compressed {
        return Err(format!(
            "binary_compressed data holds {} bytes, its header says {compressed}: truncated",
            body.len() - 8
        ));
    }
    let reader = pcd_rs::DynReader::from_bytes(bytes).map_err(|e| format!("PCD: {e}"))?;
    let names: Vec<String> = reader
        .meta()
        .field_defs
        .iter()
        .map(|f| f.name.clone())
        .collect();
    let col = |name: &str| {
        names
            .iter()
            .position(|f| f == name)
            .ok_or(format!("no '{name}' field"))
    };
    let xyz = [col("x")?, col("y")?, col("z")?];
    let normal = match normal_cols {
        Some(_) => Some([col("normal_x")?, col("normal_y")?, col("normal_z")?]),
        None => None,
    };
    let value = |r: &pcd_rs::DynRecord, k: usize, i: usize| -> Result<f64, String> {
        use pcd_rs::Field as F;
        match r.0.get(k) {
            Some(F::F32(v)) if !v.is_empty() => Ok(v[0] as f64),
            Some(F::F64(v)) if !v.is_empty() => Ok(v[0]),
            _ => Err(format!(
                "point {i}: field '{}' is not a float (TYPE F, SIZE 4 or 8)",
                names[k]
            )),
        }
    };
    let mut pts = Vec::with_capacity(n);
    let mut normals = Vec::new();
    for (i, r) in reader.enumerate() {
        let r = r.map_err(|e| format!("point {i}: {e}"))?;
        pts.push([
            value(&r, xyz[0], i)?,
            value(&r, xyz[1], i)?,
            value(&r, xyz[2], i)?,
        ]);
        if let Some([a, b, c]) = normal {
            normals.push([value(&r, a, i)?, value(&r, b, i)?, value(&r, c, i)?]);
        }
    }
    Ok((pts, normals))
}
