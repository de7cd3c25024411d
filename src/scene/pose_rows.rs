//! Pose files (CSV): grasp files and `[trajectory] csv`, read by their header or by
//! position, each row checked.

use nalgebra::Translation3;

use super::{Ctx, Pose, quat_rotation};
use crate::error::Result;

/// A row: its name (grasp files), its pose, its width (m) where the file gives one.
pub(crate) type PoseRow = (Option<String>, Pose, Option<f64>);

/// Parse pose rows (CSV). With a header row, columns are read by their names, in any
/// order ([`POSE_COLUMNS`]). Without one: `x,y,z,qx,qy,qz,qw`, an optional leading name
/// column, and with names a row may end in `width,quality` (what `postgrasp grasps
/// --csv` writes). Returns (name, pose, width) per row.
pub(crate) fn pose_rows(ctx: &Ctx, text: &str, key: &str, names: bool) -> Result<Vec<PoseRow>> {
    use rayon::prelude::*;
    let lines = content_lines(text);
    // a header names the columns, in any order: the rows are read by it
    if let Some(&(ln0, first)) = lines.first()
        && is_header(first)
    {
        let cols = Columns::of_header(ctx, key, ln0, first, names)?;
        let rows: Vec<Result<PoseRow>> = lines[1..]
            .par_iter()
            .map(|&(ln, line)| cols.row(ctx, key, ln, line))
            .collect();
        return rows.into_iter().collect();
    }
    // rows parse apart (in parallel: grasp files run to many thousands of rows); the
    // first row in the file that fails is the one reported
    let rows: Vec<Result<Option<PoseRow>>> = lines
        .par_iter()
        .enumerate()
        .map(|(i, &(ln, line))| pose_row(ctx, key, ln, line, i == 0, names))
        .collect();
    rows.into_iter().filter_map(Result::transpose).collect()
}

/// Parse the rows of a pose file with no header whose columns are `columns`, in order
/// (names as a header would give them, [`POSE_COLUMNS`]); every line is a row. An
/// unknown, repeated or missing column is an error naming `columns_key`.
pub(crate) fn pose_rows_in_columns(
    ctx: &Ctx,
    text: &str,
    key: &str,
    (columns, columns_key): (&[String], &str),
    names: bool,
) -> Result<Vec<PoseRow>> {
    use rayon::prelude::*;
    let cols = Columns::of_cells(ctx, columns_key, columns, names)?;
    let lines = content_lines(text);
    if let Some(&(ln0, first)) = lines.first()
        && is_header(first)
    {
        return Err(ctx.err(
            format!("{key} row {}", ln0 + 1),
            format!("'{first}' looks like a header: `columns` is for files without one (drop the header row, or `columns`)"),
        ));
    }
    let rows: Vec<Result<PoseRow>> = lines
        .par_iter()
        .map(|&(ln, line)| cols.row(ctx, key, ln, line))
        .collect();
    rows.into_iter().collect()
}

/// The lines that hold rows or a header (0-based line number, trimmed): blank lines and
/// `#` comments left out.
fn content_lines(text: &str) -> Vec<(usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(ln, line)| (ln, line.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'))
        .collect()
}

/// A header row: no cell is a number.
fn is_header(line: &str) -> bool {
    line.split(',').all(|c| c.trim().parse::<f64>().is_err())
}

/// The column names a pose file's header may use, each with its aliases: the pose
/// (`x, y, z, qx, qy, qz, qw`), and in grasp files `name`, `width` and `quality`.
pub const POSE_COLUMNS: [(&str, &[&str]); 10] = [
    ("x", &["x", "px", "pos_x", "tx"]),
    ("y", &["y", "py", "pos_y", "ty"]),
    ("z", &["z", "pz", "pos_z", "tz"]),
    ("qx", &["qx", "quat_x", "orientation_x"]),
    ("qy", &["qy", "quat_y", "orientation_y"]),
    ("qz", &["qz", "quat_z", "orientation_z"]),
    ("qw", &["qw", "quat_w", "orientation_w", "w"]),
    ("name", &["name", "id", "label"]),
    ("width", &["width", "opening"]),
    ("quality", &["quality", "score"]),
];

/// Where each column of a pose file with a header is.
struct Columns {
    /// Cell index of x, y, z, qx, qy, qz, qw.
    pose: [usize; 7],
    name: Option<usize>,
    width: Option<usize>,
    /// Cells a row must have.
    count: usize,
}

impl Columns {
    /// The columns a header row names (at 0-based line `ln`); an unknown, repeated or
    /// missing column is an error naming it. Without `names` (a trajectory), only the
    /// pose's columns are known.
    fn of_header(ctx: &Ctx, key: &str, ln: usize, line: &str, names: bool) -> Result<Columns> {
        let cells: Vec<String> = line.split(',').map(|c| c.to_string()).collect();
        Self::of_cells(
            ctx,
            &format!("{key} header (line {})", ln + 1),
            &cells,
            names,
        )
    }

    /// The columns `cells` name, in order; errors name `whence`.
    fn of_cells(ctx: &Ctx, whence: &str, cells: &[String], names: bool) -> Result<Columns> {
        let known: &[(&str, &[&str])] = if names {
            &POSE_COLUMNS
        } else {
            &POSE_COLUMNS[..7]
        };
        let list = known.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ");
        let mut at: [Option<usize>; 10] = [None; 10];
        let cells: Vec<String> = cells.iter().map(|c| c.trim().to_lowercase()).collect();
        for (k, c) in cells.iter().enumerate() {
            let Some(i) = known
                .iter()
                .position(|(_, aliases)| aliases.contains(&c.as_str()))
            else {
                return Err(ctx.err(
                    whence,
                    format!("column {} ('{c}') is not one of {list}", k + 1),
                ));
            };
            if at[i].replace(k).is_some() {
                return Err(ctx.err(whence, format!("column '{}' is given twice", known[i].0)));
            }
        }
        let mut pose = [0; 7];
        for (i, p) in pose.iter_mut().enumerate() {
            *p = at[i].ok_or_else(|| {
                ctx.err(
                    whence,
                    format!(
                        "no '{}' column (a pose needs x, y, z, qx, qy, qz, qw)",
                        known[i].0
                    ),
                )
            })?;
        }
        Ok(Columns {
            pose,
            name: at[7],
            width: at[8],
            count: cells.len(),
        })
    }

    /// One row, read by the header.
    fn row(&self, ctx: &Ctx, key: &str, ln: usize, line: &str) -> Result<PoseRow> {
        let at = || format!("{key} row {}", ln + 1);
        let cells: Vec<&str> = line.split(',').map(|c| c.trim()).collect();
        if cells.len() != self.count {
            return Err(ctx.err(
                at(),
                format!("{} cells, the header names {}", cells.len(), self.count),
            ));
        }
        let num = |k: usize| -> Result<f64> {
            cells[k].parse::<f64>().map_err(|_| {
                ctx.err(
                    at(),
                    format!("column {} ('{}') is not a number", k + 1, cells[k]),
                )
            })
        };
        let mut v = [0.0; 7];
        for (x, &k) in v.iter_mut().zip(&self.pose) {
            *x = num(k)?;
        }
        let pose = checked_pose(ctx, &at(), &v)?;
        let width = match self.width {
            Some(k) => Some(checked_width(ctx, &at(), num(k)?)?),
            None => None,
        };
        Ok((self.name.map(|k| cells[k].to_string()), pose, width))
    }
}

/// One row of [`pose_rows`] (`line`: trimmed, not empty, not a comment, at 0-based
/// line `ln` of `key`'s file): `None` for a header (`first`: the file's first row, and
/// no cell of it a number).
fn pose_row(
    ctx: &Ctx,
    key: &str,
    ln: usize,
    line: &str,
    first: bool,
    names: bool,
) -> Result<Option<PoseRow>> {
    // formatted only for an error
    let at = || format!("{key} row {}", ln + 1);
    let cells: Vec<&str> = line.split(',').map(|c| c.trim()).collect();
    let (name, nums) = if names && (cells.len() == 8 || cells.len() == 10) {
        (Some(cells[0].to_string()), &cells[1..])
    } else {
        (None, &cells[..])
    };
    let parsed: std::result::Result<Vec<f64>, _> = nums.iter().map(|c| c.parse::<f64>()).collect();
    let Ok(v) = parsed else {
        if first && nums.iter().all(|c| c.parse::<f64>().is_err()) {
            return Ok(None);
        }
        let bad = nums
            .iter()
            .position(|c| c.parse::<f64>().is_err())
            .unwrap_or(0);
        return Err(ctx.err(
            at(),
            format!(
                "column {} ('{}') is not a number",
                bad + 1 + name.is_some() as usize,
                nums[bad]
            ),
        ));
    };
    let width = if name.is_some() && v.len() == 9 {
        Some(checked_width(ctx, &at(), v[7])?)
    } else {
        None
    };
    let v = if width.is_some() { &v[..7] } else { &v[..] };
    if v.len() != 7 {
        return Err(ctx.err(
            at(),
            format!(
                "expected 7 numbers x,y,z,qx,qy,qz,qw{}, got {}",
                if names {
                    " (after an optional name)"
                } else {
                    ""
                },
                v.len()
            ),
        ));
    }
    Ok(Some((name, checked_pose(ctx, &at(), v)?, width)))
}

/// A row's width (m), checked: finite and at least 0. `at` names the row.
fn checked_width(ctx: &Ctx, at: &str, w: f64) -> Result<f64> {
    if w.is_finite() && w >= 0.0 {
        Ok(w)
    } else {
        Err(ctx.err(
            at,
            format!("width {w} is not a width (a finite number >= 0, m)"),
        ))
    }
}

/// The pose of a row's seven numbers `x, y, z, qx, qy, qz, qw`, checked: finite, within
/// reach of the origin, a quaternion with a length. `at` names the row.
fn checked_pose(ctx: &Ctx, at: &str, v: &[f64]) -> Result<Pose> {
    if v.iter().any(|x| !x.is_finite()) {
        ctx.finite(at, v)?;
    }
    crate::robot::check_coordinates(&[v[0], v[1], v[2]]).map_err(|m| ctx.err(at, m))?;
    let rot = quat_rotation([v[3], v[4], v[5], v[6]])
        .ok_or_else(|| ctx.err(at, "zero-length quaternion"))?;
    Ok(Pose::from_parts(Translation3::new(v[0], v[1], v[2]), rot))
}
