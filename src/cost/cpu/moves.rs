//! The sampling rule's bound: the largest body-sphere displacement between
//! consecutive steps of a row, f32 in lanes across steps.

use rayon::prelude::*;

use super::Isa;
use super::vector::{self as lanes, Lanes};
use crate::batch::Batch;

/// One frame's displacement bound for W step pairs: `d(i, j)` is the change of pose
/// entry (row i, column j) between the pair's steps; the bound centre's move
/// `|d c + d_t|` plus `|d_R|_F` times `spread`. Every path computes it in this order.
#[inline(always)]
fn frame_move<V: Lanes>(d: impl Fn(usize, usize) -> V, c: [f32; 3], spread: f32) -> V {
    let (mut moved2, mut dr) = (V::splat(0.0), V::splat(0.0));
    for i in 0..3 {
        let d: [V; 4] = std::array::from_fn(|j| d(i, j));
        let e = d[0].mul_add(
            V::splat(c[0]),
            d[1].mul_add(V::splat(c[1]), d[2].mul_add(V::splat(c[2]), d[3])),
        );
        moved2 = e.mul_add(e, moved2);
        dr = d[0].mul_add(d[0], d[1].mul_add(d[1], d[2].mul_add(d[2], dr)));
    }
    dr.sqrt().mul_add(V::splat(spread), moved2.sqrt())
}

/// Per lane group: the largest sphere displacement between consecutive steps of one
/// row (see [`crate::sweep::max_step_displacement`]), f32 in lanes across steps, the
/// poses gathered.
#[inline(always)]
fn row_moves<V: Lanes>(
    row: &[f32],
    steps: usize,
    frames: &[([f32; 3], f32, usize)],
    n_frames: usize,
) -> f32 {
    let w = V::W;
    let mut m = V::splat(0.0);
    // pairs (k - 1, k) for k = 1..steps, W at a time; lanes past the end repeat the last
    for g0 in (1..steps).step_by(w) {
        let valid = w.min(steps - g0);
        let at = |back: usize| -> [i32; 16] {
            std::array::from_fn(|l| ((g0 + l.min(valid - 1) - back) * n_frames * 12) as i32)
        };
        let (now, before) = (at(0), at(1));
        for &(c, spread, f) in frames {
            let base = &row[f * 12..];
            // SAFETY: every index is (step * n_frames + f) * 12 + i * 4 + j of a step
            // below `steps`, with f < n_frames and i * 4 + j < 12: inside the row
            let d = |i: usize, j: usize| unsafe {
                V::gather(&base[i * 4 + j..], &now).sub(V::gather(&base[i * 4 + j..], &before))
            };
            m = m.max(frame_move(d, c, spread));
        }
    }
    m.reduce_max()
}

/// Values per transposed column: the step before a group, then its 16 steps.
#[cfg(target_arch = "x86_64")]
const COLUMN: usize = 17;

/// [`row_moves`] on AVX-512 without gathers (slow on some CPUs): 16 steps at a time
/// are transposed in registers, 16 x 16 floats a block, into one column per pose
/// entry (the step before the group first, then the group's), so that both steps of
/// every pair load contiguously. The same operations on the same values: the same
/// bits. Lanes past the last step repeat it (a zero move, as the maximum allows).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn row_moves_avx512(
    row: &[f32],
    steps: usize,
    frames: &[([f32; 3], f32, usize)],
    n_frames: usize,
) -> f32 {
    let width = n_frames * 12;
    let blocks = width.div_ceil(16);
    assert!(
        row.len() >= steps * width,
        "a row of {steps} steps of {width}"
    );
    let mut cols = vec![0.0f32; blocks * 16 * COLUMN];
    for (c, v) in row[..width].iter().enumerate() {
        cols[c * COLUMN] = *v;
    }
    let mut m = lanes::Avx512::splat(0.0);
    for g0 in (1..steps).step_by(16) {
        let last = steps - 1;
        let mut r = [lanes::Avx512::splat(0.0); 16];
        for b in 0..blocks {
            let n = (width - b * 16).min(16);
            if g0 + 15 <= last {
                // SAFETY: rows g0..g0 + 16 of `width` floats, each read from float
                // b * 16 for n <= width - b * 16: inside the row (asserted above)
                unsafe {
                    lanes::Avx512::load_columns(&row[g0 * width + b * 16..], width, n, &mut r)
                };
            } else {
                // the last group: steps past the end repeat the last
                let mut block = [0.0f32; 16 * 16];
                for l in 0..16 {
                    let k = (g0 + l).min(last);
                    block[l * 16..l * 16 + n].copy_from_slice(&row[k * width + b * 16..][..n]);
                }
                // SAFETY: 16 rows of 16 floats, n <= 16
                unsafe { lanes::Avx512::load_columns(&block, 16, n, &mut r) };
            }
            for (t, v) in r.iter().take(n).enumerate() {
                let at = (b * 16 + t) * COLUMN + 1;
                v.store(&mut cols[at..at + 16]);
            }
        }
        for &(c, spread, f) in frames {
            let d = |i: usize, j: usize| {
                let col = &cols[(f * 12 + i * 4 + j) * COLUMN..];
                lanes::Avx512::load(&col[1..]).sub(lanes::Avx512::load(col))
            };
            m = m.max(frame_move(d, c, spread));
        }
        for c in 0..width {
            cols[c * COLUMN] = cols[c * COLUMN + 16];
        }
    }
    m.reduce_max()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn row_moves_avx2(row: &[f32], steps: usize, frames: &[([f32; 3], f32, usize)], n: usize) -> f32 {
    row_moves::<lanes::Avx2>(row, steps, frames, n)
}

/// What the displacement bound needs of a sphere table: per frame with spheres, its
/// bound centre (frame, m), the farthest sphere centre from it (m) and its index.
#[derive(Debug, Clone)]
pub struct MoveBound {
    frames: Vec<([f32; 3], f32, usize)>,
    n_frames: usize,
    isa: Isa,
}

impl MoveBound {
    pub fn new(table: &crate::batch::SphereTable, isa: Isa) -> Self {
        let frames = table
            .frames
            .iter()
            .enumerate()
            .filter(|(_, f)| f.count > 0)
            .map(|(i, f)| {
                let c = [f.bound[0], f.bound[1], f.bound[2]];
                let spread = table.spheres[f.first as usize..(f.first + f.count) as usize]
                    .iter()
                    .map(|s| crate::batch::centre_distance(s, c))
                    .fold(0.0f64, f64::max);
                (c, spread as f32, i)
            })
            .collect();
        MoveBound {
            frames,
            n_frames: table.frames(),
            isa,
        }
    }

    /// No frame carries a sphere: nothing moves.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// One row's largest step-to-step sphere displacement, f32, before rounding up
    /// (`row`: its `steps x frames` poses).
    pub fn row(&self, row: &[crate::batch::PackedPose], steps: usize) -> f32 {
        if steps < 2 || self.frames.is_empty() {
            return 0.0;
        }
        let row: &[f32] = bytemuck::cast_slice(row);
        let (frames, n) = (&self.frames[..], self.n_frames);
        #[cfg(target_arch = "x86_64")]
        {
            if self.isa == Isa::Avx512 && std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F (checked just above).
                return unsafe { row_moves_avx512(row, steps, frames, n) };
            }
            if self.isa == Isa::Avx2
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                return unsafe { row_moves_avx2(row, steps, frames, n) };
            }
        }
        row_moves::<lanes::Portable>(row, steps, frames, n)
    }

    /// The bound over rows whose [`MoveBound::row`] maximum is `m` (m): rounded up by
    /// more than the f32 arithmetic can lose (a few dozen operations on numbers of a
    /// metre or less).
    pub fn rounded_up(m: f32) -> f64 {
        m as f64 * (1.0 + 1e-5) + 1e-6
    }
}

/// An upper bound on the largest body-sphere displacement between consecutive steps
/// over all rows of `batch` (m), in f32 lanes: per frame with spheres, the bound
/// centre's move `(R_b - R_a) c + (t_b - t_a)` plus the Frobenius norm of `R_b - R_a`
/// (which bounds its spectral norm) times the farthest sphere centre from `c`; rounded
/// up by more than the f32 arithmetic can lose. (The sweep takes it row by row with
/// [`MoveBound`]: the IK for the rows it wrote, pack for the rows it computes.)
pub fn max_step_displacement(batch: &Batch, isa: Isa) -> f64 {
    let bound = MoveBound::new(&batch.table, isa);
    if batch.steps < 2 || bound.frames.is_empty() {
        return 0.0;
    }
    let m = (0..batch.rows)
        .into_par_iter()
        .map(|r| bound.row(batch.row(r), batch.steps))
        .reduce(|| 0.0, f32::max);
    MoveBound::rounded_up(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of random poses: `steps x n_frames` poses of 12 floats, each entry a small
    /// walk from the last step's (so moves are of the size the rule sees).
    fn random_row(rng: &mut crate::rng::Rng, steps: usize, n_frames: usize) -> Vec<f32> {
        let w = n_frames * 12;
        let mut row = vec![0.0f32; steps * w];
        for k in 0..steps {
            for c in 0..w {
                let before = if k > 0 { row[(k - 1) * w + c] } else { 0.0 };
                row[k * w + c] = before + rng.uniform(-0.05, 0.05) as f32;
            }
        }
        row
    }

    fn frames_of(rng: &mut crate::rng::Rng, n_frames: usize) -> Vec<([f32; 3], f32, usize)> {
        (0..n_frames)
            .filter(|f| f % 3 != 1)
            .map(|f| {
                let c = [0, 1, 2].map(|_| rng.uniform(-0.2, 0.2) as f32);
                (c, rng.uniform(0.0, 0.3) as f32, f)
            })
            .collect()
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn transposed_moves_equal_gathered_moves_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx512f") {
            return;
        }
        let mut rng = crate::rng::Rng::new(7);
        // Panda-like 8 frames (whole 16-float blocks), 7 and 1 (a partial block), and
        // steps below, at and past a lane group
        for (steps, n_frames) in [(100, 8), (2, 8), (16, 8), (17, 8), (33, 7), (5, 1), (41, 3)] {
            let row = random_row(&mut rng, steps, n_frames);
            let frames = frames_of(&mut rng, n_frames);
            let gathered = row_moves::<lanes::Portable>(&row, steps, &frames, n_frames);
            // SAFETY: the CPU supports AVX-512F (checked above)
            let transposed = unsafe { row_moves_avx512(&row, steps, &frames, n_frames) };
            assert!(gathered > 0.0, "{steps} x {n_frames}");
            assert_eq!(
                gathered.to_bits(),
                transposed.to_bits(),
                "{steps} x {n_frames}: {gathered} vs {transposed}"
            );
            // the rejecting case: a frame's translation at the last step moved by 1 m
            // (a lane past the end of a group, or the last of a full one): the bound
            // must grow by about that
            let mut moved = row.clone();
            let (f, k) = (frames[0].2, steps - 1);
            moved[k * n_frames * 12 + f * 12 + 3] += 1.0;
            // SAFETY: as above
            let after = unsafe { row_moves_avx512(&moved, steps, &frames, n_frames) };
            assert!(after > transposed + 0.5, "{steps} x {n_frames}: {after}");
            assert_eq!(
                after.to_bits(),
                row_moves::<lanes::Portable>(&moved, steps, &frames, n_frames).to_bits()
            );
        }
    }
}
