//! COLLADA (`.dae`) meshes, read with openrr's `mesh-loader` (its node transforms)
//! and brought into the URDF's Z-up metres here: the document's `<unit meter>` and
//! `<up_axis>`.

use std::path::Path;

use super::mesh::TriMesh;

/// Which axis of the document points up (COLLADA `<asset><up_axis>`; Y by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpAxis {
    X,
    Y,
    Z,
}

/// What a COLLADA document's `<asset>` says of its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    /// `<up_axis>` (Y_UP when it says none, as COLLADA does).
    pub up: UpAxis,
    /// `<unit meter>`: metres per document unit (1 when it says none).
    pub meter: f64,
    /// The byte range of the `<unit>` element in the text, if there is one.
    unit_range: Option<std::ops::Range<usize>>,
}

/// The document's `<asset>`: its up axis and unit. Errors name what is wrong.
pub fn asset(text: &str) -> Result<Asset, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("not readable XML: {e}"))?;
    let root = doc.root_element();
    if !root.has_tag_name("COLLADA") {
        return Err(format!(
            "the root element is <{}>, not <COLLADA>",
            root.tag_name().name()
        ));
    }
    let asset = root.children().find(|n| n.has_tag_name("asset"));
    let child = |name: &str| asset.and_then(|a| a.children().find(|n| n.has_tag_name(name)));
    let up = match child("up_axis").and_then(|n| n.text()).map(str::trim) {
        None | Some("Y_UP") => UpAxis::Y,
        Some("Z_UP") => UpAxis::Z,
        Some("X_UP") => UpAxis::X,
        Some(other) => return Err(format!("<up_axis> is '{other}' (X_UP, Y_UP or Z_UP)")),
    };
    let unit = child("unit");
    let meter = match unit.and_then(|u| u.attribute("meter")) {
        None => 1.0,
        Some(m) => match m.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => v,
            _ => return Err(format!("<unit meter=\"{m}\"> is not a positive number")),
        },
    };
    Ok(Asset {
        up,
        meter,
        unit_range: unit.map(|u| u.range()),
    })
}

/// The document's `<asset><up_axis>`.
pub fn up_axis(text: &str) -> Result<UpAxis, String> {
    asset(text).map(|a| a.up)
}

/// `point` of a document whose `up` axis points up, in the URDF's Z-up frame: Z_UP as
/// written; Y_UP turned +90 degrees about x (y up becomes z up); X_UP turned -90
/// degrees about y (x up becomes z up).
pub fn to_z_up(up: UpAxis, [x, y, z]: [f64; 3]) -> [f64; 3] {
    match up {
        UpAxis::Z => [x, y, z],
        UpAxis::Y => [x, -z, y],
        UpAxis::X => [-z, y, x],
    }
}

/// Every triangle of every geometry a COLLADA file places in its scene (m, Z up).
/// Errors name what is wrong; the caller adds the file.
pub fn read_collada(path: &Path) -> Result<TriMesh, String> {
    let bytes = super::mesh::read_regular_file(path)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| format!("not a readable COLLADA file: not UTF-8 text: {e}"))?;
    let asset = asset(text).map_err(|e| format!("not a readable COLLADA file: {e}"))?;
    // The reader scales by the unit before the nodes' translations, not after; so it
    // is given the document without its <unit>, and the whole scene is scaled here.
    let unitless: Vec<u8> = match &asset.unit_range {
        Some(r) => [&bytes[..r.start], &bytes[r.end..]].concat(),
        None => bytes,
    };
    let scene = mesh_loader::Loader::default()
        .load_collada_from_slice(&unitless, path)
        .map_err(|e| format!("not a readable COLLADA file: {e}"))?;
    let (up, k) = (asset.up, asset.meter);
    let mut out = TriMesh::default();
    for m in &scene.meshes {
        let base = u32::try_from(out.vertices.len())
            .map_err(|_| "more vertices than a mesh can index".to_string())?;
        out.vertices.extend(
            m.vertices
                .iter()
                .map(|v| to_z_up(up, [v[0] as f64 * k, v[1] as f64 * k, v[2] as f64 * k])),
        );
        let n = m.vertices.len() as u64;
        for (k, f) in m.faces.iter().enumerate() {
            if f.iter().any(|&i| u64::from(i) >= n) {
                return Err(format!(
                    "mesh '{}': triangle {k} {f:?} indexes past its {n} vertices",
                    m.name
                ));
            }
            out.triangles.push(f.map(|i| base + i));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_axes_turn_onto_z() {
        // the document's up axis lands on +z, and the turn keeps handedness
        assert_eq!(to_z_up(UpAxis::Y, [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(to_z_up(UpAxis::X, [1.0, 0.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(to_z_up(UpAxis::Z, [1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
        for up in [UpAxis::X, UpAxis::Y] {
            let (a, b) = (to_z_up(up, [1.0, 0.0, 0.0]), to_z_up(up, [0.0, 1.0, 0.0]));
            let cross = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            assert_eq!(cross, to_z_up(up, [0.0, 0.0, 1.0]), "{up:?} is a rotation");
        }
    }

    #[test]
    fn up_axis_errors_name_the_problem() {
        assert!(up_axis("<x/>").unwrap_err().contains("<x>"));
        assert!(up_axis("not xml").unwrap_err().contains("XML"));
        let bad = r#"<COLLADA><asset><up_axis>W_UP</up_axis></asset></COLLADA>"#;
        assert!(up_axis(bad).unwrap_err().contains("W_UP"));
        assert_eq!(up_axis("<COLLADA/>").unwrap(), UpAxis::Y);
        let bad = r#"<COLLADA><asset><unit meter="-1"/></asset></COLLADA>"#;
        assert!(asset(bad).unwrap_err().contains("-1"));
        let mm = r#"<COLLADA><asset><unit meter="0.001"/></asset></COLLADA>"#;
        assert_eq!(asset(mm).unwrap().meter, 0.001);
    }
}
