//! CPU twin of `shaders/transpose_poses.wgsl`: a chunk's frame poses from the batch's
//! `[invocation][frame]` of `[R | t]` rows to `[frame][row][invocation]`, the order the
//! GPU's `sample_cost` reads (coalesced). The values are moved, nothing is computed.

use crate::batch::PackedPose;

/// `src` (`invocations x frames` poses) in kernel order: entry
/// `(3 f + row) * invocations + s` is row `row` of frame `f`'s pose at invocation `s`.
pub fn transpose_poses(src: &[PackedPose], frames: usize) -> Vec<[f32; 4]> {
    let per = frames * 3;
    let n = src.len() / frames.max(1);
    let rows: &[[f32; 4]] = bytemuck::cast_slice(src);
    let mut out = vec![[0.0f32; 4]; rows.len()];
    for (i, r) in rows.iter().enumerate() {
        out[(i % per) * n + i / per] = *r;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_rows_land_where_the_kernel_reads_them() {
        // 3 invocations x 2 frames, every float distinct
        let src: Vec<PackedPose> = (0..6)
            .map(|e| PackedPose {
                rows: std::array::from_fn(|r| std::array::from_fn(|c| (e * 12 + r * 4 + c) as f32)),
            })
            .collect();
        let out = transpose_poses(&src, 2);
        for s in 0..3 {
            for f in 0..2 {
                for row in 0..3 {
                    assert_eq!(out[(3 * f + row) * 3 + s], src[s * 2 + f].rows[row]);
                }
            }
        }
    }
}
