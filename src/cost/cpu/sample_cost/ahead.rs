//! Asking for a later lane group's poses a few cache lines at a time while this one
//! is scored.

use super::direct::{PREFETCH_GROUPS, PREFETCH_L2_GROUPS};

/// Lines of a later lane group's poses asked for into L1, [`AHEAD_LINES`] at a time
/// as the current group is scored (per obstacle), the rest at its end. A score from
/// the poses reads them lane by lane ([`Lanes::gather12`]), and a read that misses
/// waits on memory for its lines: on the 2-core dev VM, before this, the first gather
/// of each group was a sixth of a one-shot score's time. Asking for a group's 96 lines
/// at once stalls as long, once the core's few outstanding misses are taken, so they
/// are spread out.
pub(crate) struct PosesAhead {
    /// Spans of consecutive steps' poses: the address of the first line, one past the last.
    spans: [(usize, usize); 16],
    n: usize,
    /// The span being asked for, and its next line.
    at: usize,
    line: usize,
}

/// Lines a [`PosesAhead`] asks for per obstacle scored.
pub(crate) const AHEAD_LINES: usize = 12;

impl PosesAhead {
    pub(crate) const NONE: Self = Self {
        spans: [(0, 0); 16],
        n: 0,
        at: 0,
        line: 0,
    };

    /// The poses of the steps `lanes` (each `(row, step)`, every frame's pose).
    #[inline(always)]
    pub(crate) fn new(floats: &[f32], lanes: &[(u32, u32)], steps: usize, n_frames: usize) -> Self {
        let record = n_frames * 12;
        let at = |(r, k): (u32, u32)| (r as usize * steps + k as usize) * record;
        let base = floats.as_ptr() as usize;
        let mut me = Self::NONE;
        let mut i = 0;
        while i < lanes.len() {
            // the run of lanes whose records follow one another
            let start = at(lanes[i]);
            let mut end = start + record;
            i += 1;
            while i < lanes.len() && at(lanes[i]) == end {
                end += record;
                i += 1;
            }
            me.spans[me.n] = ((base + start * 4) & !63, base + end * 4);
            me.n += 1;
        }
        me.line = me.spans[0].0;
        me
    }

    /// Ask for up to `lines` more lines.
    #[inline(always)]
    pub(crate) fn issue(&mut self, mut lines: usize) {
        while lines > 0 && self.at < self.n {
            let end = self.spans[self.at].1;
            while lines > 0 && self.line < end {
                crate::cost::cpu::vector::prefetch::<1>(self.line as *const f32);
                self.line += 64;
                lines -= 1;
            }
            if self.line >= end {
                self.at += 1;
                if self.at < self.n {
                    self.line = self.spans[self.at].0;
                }
            }
        }
    }
}

/// [`fetch_ahead`] for one vector's line (`p`: its first lane).
#[inline(always)]
pub(crate) fn fetch_line_ahead(p: *const f32, group: usize) {
    if group > 0 {
        crate::cost::cpu::vector::prefetch::<1>(p.wrapping_add(group * PREFETCH_GROUPS));
        crate::cost::cpu::vector::prefetch::<2>(p.wrapping_add(group * PREFETCH_L2_GROUPS));
    }
}
