//! MoveIt's `.scene` text format (`PlanningScene::loadGeometryFromStream`, with
//! geometric_shapes' `constructShapeFromText`): a scene name line, then objects
//! `* name`, each with (in the format since MoveIt 1.0) its pose, a shape count, each
//! shape's type, dimensions, pose and colour, then (again since 1.0) its subframes;
//! `.` ends the scene. Poses are `x y z` then `qx qy qz qw`. Read into
//! [`WorldObject`]s; both formats, told apart as MoveIt does (the line after the
//! first `*` holds spaces in the newer one).

use std::path::Path;

use super::world_files::{Placed, WorldKind, WorldObject};
use crate::geometry::TriMesh;

/// Most vertices or triangles of one inline mesh.
const MAX_INLINE: usize = 2_000_000;

#[derive(Clone)]
enum Token {
    /// `* name`: an object starts (the rest of the line is its name).
    Object(String),
    Word(String),
}

struct Tokens {
    items: Vec<(usize, Token)>,
    at: usize,
}

impl Tokens {
    fn new(body: &str, first_line: usize) -> Self {
        let mut items = Vec::new();
        for (i, line) in body.lines().enumerate() {
            let ln = first_line + i;
            let t = line.trim();
            if let Some(rest) = t.strip_prefix('*')
                && (rest.is_empty() || rest.starts_with(char::is_whitespace))
            {
                items.push((ln, Token::Object(rest.trim().to_string())));
                continue;
            }
            for w in t.split_whitespace() {
                items.push((ln, Token::Word(w.to_string())));
            }
        }
        Tokens { items, at: 0 }
    }

    /// The line of the token read last (or the last line).
    fn line(&self) -> usize {
        self.items
            .get(self.at.saturating_sub(1))
            .or(self.items.last())
            .map_or(1, |t| t.0)
    }

    fn next(&mut self, what: &str) -> Result<Token, String> {
        let here = self.line();
        let t = self
            .items
            .get(self.at)
            .ok_or_else(|| format!("line {here}: the file ends where {what} was expected"))?;
        self.at += 1;
        Ok(t.1.clone())
    }

    fn word(&mut self, what: &str) -> Result<String, String> {
        match self.next(what)? {
            Token::Word(w) => Ok(w),
            Token::Object(n) => Err(format!(
                "line {}: '* {n}' where {what} was expected",
                self.line()
            )),
        }
    }

    fn num(&mut self, what: &str) -> Result<f64, String> {
        let w = self.word(what)?;
        let v: f64 = w
            .parse()
            .map_err(|_| format!("line {}: '{w}' is not a number ({what})", self.line()))?;
        if !v.is_finite() {
            return Err(format!("line {}: {what} {w} is not finite", self.line()));
        }
        Ok(v)
    }

    fn count(&mut self, what: &str, most: usize) -> Result<usize, String> {
        let w = self.word(what)?;
        let n: usize = w
            .parse()
            .map_err(|_| format!("line {}: '{w}' is not a count ({what})", self.line()))?;
        if n > most {
            return Err(format!(
                "line {}: {what} {n} is more than {most}",
                self.line()
            ));
        }
        Ok(n)
    }

    fn nums<const N: usize>(&mut self, what: &str) -> Result<[f64; N], String> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.num(what)?;
        }
        Ok(out)
    }

    fn pose(&mut self, what: &str) -> Result<Placed, String> {
        let xyz = self.nums::<3>(&format!("{what} position"))?;
        let quat = self.nums::<4>(&format!("{what} quaternion"))?;
        Ok(Placed { xyz, quat })
    }
}

/// The objects of a MoveIt `.scene` file. An inline mesh is kept as its triangles;
/// a plane is refused (it has no inside). Errors name the line.
pub fn read(file: &Path) -> Result<Vec<WorldObject>, String> {
    let bytes = crate::geometry::read_regular_file(file)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| "not UTF-8 text".to_string())?;
    let (_, body) = text.split_once('\n').unwrap_or((text, ""));
    // MoveIt's own test: the line after the first '*' line holds spaces in the newer
    // format (an object pose), a single number (the shape count) in the older one
    let lines: Vec<&str> = body.lines().collect();
    let newer = lines
        .iter()
        .position(|l| l.trim_start().starts_with('*'))
        .and_then(|i| lines.get(i + 1))
        .is_some_and(|l| l.trim().contains(char::is_whitespace));
    let mut t = Tokens::new(body, 2);
    let mut out: Vec<WorldObject> = Vec::new();
    loop {
        let name = match t.next("'* name' or '.'")? {
            Token::Word(w) if w == "." => break,
            Token::Word(w) => {
                return Err(format!(
                    "line {}: unknown marker '{w}' (an object starts with '* name'; '.' ends the scene)",
                    t.line()
                ));
            }
            Token::Object(n) => n,
        };
        let ln = t.line();
        if name.is_empty() {
            return Err(format!("line {ln}: an object has no name"));
        }
        let world_from_object = if newer {
            t.pose(&format!("object '{name}' pose"))?
        } else {
            Placed::identity()
        };
        let n = t.count(&format!("object '{name}' shape count"), 10_000)?;
        let mut shapes = Vec::with_capacity(n);
        for k in 0..n {
            let what = format!("object '{name}' shape {k}");
            let ty = t.word(&format!("{what} type"))?;
            let kind = match ty.as_str() {
                "box" => WorldKind::Box {
                    size: t.nums::<3>(&format!("{what} box size"))?,
                },
                "sphere" => WorldKind::Sphere {
                    radius: t.num(&format!("{what} sphere radius"))?,
                },
                "cylinder" => {
                    let [radius, length] =
                        t.nums::<2>(&format!("{what} cylinder radius, length"))?;
                    WorldKind::Cylinder { radius, length }
                }
                "cone" => {
                    let [radius, length] = t.nums::<2>(&format!("{what} cone radius, length"))?;
                    WorldKind::Cone { radius, length }
                }
                "mesh" => WorldKind::Inline(inline_mesh(&mut t, &what)?),
                "plane" => {
                    return Err(format!(
                        "line {}: {what} is a plane, which has no inside (give a planes obstacle: n . x <= o)",
                        t.line()
                    ));
                }
                other => {
                    return Err(format!(
                        "line {}: {what}: unknown shape '{other}' (box, sphere, cylinder, cone, mesh)",
                        t.line()
                    ));
                }
            };
            let object_from_shape = t.pose(&format!("{what} pose"))?;
            let _colour = t.nums::<4>(&format!("{what} colour (r g b a)"))?;
            shapes.push((object_from_shape, kind));
        }
        if newer {
            let subframes = t.count(&format!("object '{name}' subframe count"), 10_000)?;
            for _ in 0..subframes {
                t.word(&format!("object '{name}' subframe name"))?;
                t.pose(&format!("object '{name}' subframe"))?;
            }
        }
        if shapes.is_empty() {
            continue;
        }
        // a later object of the same name replaces the earlier, as in MoveIt
        out.retain(|o| o.name != name);
        out.push(WorldObject {
            name,
            world_from_object,
            shapes,
        });
    }
    if out.is_empty() {
        return Err("the scene holds no object with a shape".into());
    }
    Ok(out)
}

/// `v t`, then `v` lines of `x y z`, then `t` lines of vertex indices.
fn inline_mesh(t: &mut Tokens, what: &str) -> Result<TriMesh, String> {
    let v = t.count(&format!("{what} mesh vertex count"), MAX_INLINE)?;
    let n = t.count(&format!("{what} mesh triangle count"), MAX_INLINE)?;
    let mut vertices = Vec::with_capacity(v);
    for i in 0..v {
        vertices.push(t.nums::<3>(&format!("{what} vertex {i}"))?);
    }
    let mut triangles = Vec::with_capacity(n);
    for i in 0..n {
        let mut tri = [0u32; 3];
        for c in &mut tri {
            let k = t.count(&format!("{what} triangle {i}"), v.saturating_sub(1))?;
            *c = k as u32;
        }
        triangles.push(tri);
    }
    if triangles.is_empty() {
        return Err(format!(
            "line {}: {what}: a mesh with no triangles",
            t.line()
        ));
    }
    Ok(TriMesh {
        vertices,
        triangles,
    })
}
