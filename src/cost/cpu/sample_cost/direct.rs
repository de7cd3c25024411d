//! The direct path: frames of at most `DIRECT_SPHERES` spheres, each sphere's world
//! centre against every plane of an obstacle, a box's opposite faces as one slab.

use super::ahead::fetch_line_ahead;
use super::clusters::PairedSum;
use super::tables::DirectPlanes;
use crate::cost::cpu::vector::Lanes;

/// Kept direct centres are read this many lane groups ahead of their use.
pub(crate) const PREFETCH_GROUPS: usize = 2;
/// ... and into L2 this many ahead, so the lines L1 waits for come from L2, not memory
/// (on the 2-core dev VM, `bench cost` at 20 points: about 14.5 -> 13 ms a frame).
pub(crate) const PREFETCH_L2_GROUPS: usize = 16;

/// One obstacle's terms over every direct sphere (see [`LaneFrame::direct`] and
/// [`DirectPlanes`]): `cen` the spheres' centres in this lane group (as
/// [`kept_values`] lays them out: `x`, `y`, `z`, `W` lanes each, per sphere; `group`
/// the floats of one lane group, 0: nothing asked for ahead), `index` their body
/// indices. Each sphere's `h` sums its slabs' then its single planes' excesses, its
/// clearance term is the largest excess (slabs' clamped at 0, see [`slab_excess`];
/// it lowers `top`); live spheres' terms are summed in pairs ([`add_pair`]). Returns the summed terms, the colliding spheres and the smallest
/// colliding body index per lane (+inf if none).
#[inline(always)]
pub(crate) fn direct<V: Lanes>(
    cen: &[f32],
    group: usize,
    d: &DirectPlanes,
    index: &[f32],
    dv: V,
    top: &mut V,
) -> (V, V, V) {
    let zero = V::splat(0.0);
    let np = d.slabs.len() + d.singles.len();
    let mut sums = DirectSums::new();
    for (k, &j) in index.iter().enumerate() {
        if d.skip.as_ref().is_some_and(|sk| sk[k]) {
            continue;
        }
        let (cx, cy, cz) = centre(cen, group, k);
        let off = &d.off[k * np..(k + 1) * np];
        let (mut h, mut t) = (zero, V::splat(f32::NEG_INFINITY));
        for (p, a) in d.slabs.iter().zip(off) {
            let p = [
                V::splat(p[0]),
                V::splat(p[1]),
                V::splat(p[2]),
                V::splat(p[3]),
            ];
            let e = slab_excess(p, cx, cy, cz, *a);
            h = h.add(e);
            t = t.max(e);
        }
        for (p, o) in d.singles.iter().zip(&off[d.slabs.len()..]) {
            let e = V::splat(p[0]).mul_add(
                cx,
                V::splat(p[1]).mul_add(cy, V::splat(p[2]).mul_add(cz, V::splat(*o))),
            );
            h = h.add(e.max(zero));
            t = t.max(e);
        }
        sums.sphere(h, t, j, dv, top);
    }
    sums.finish()
}

/// A direct block's running sums: the live spheres' terms in pairs sharing a
/// reciprocal ([`PairedSum`]), the colliding spheres and the smallest colliding body
/// index per lane (+inf if none).
pub(crate) struct DirectSums<V> {
    terms: PairedSum<V>,
    hits: V,
    first: V,
}

impl<V: Lanes> DirectSums<V> {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Self {
            terms: PairedSum::new(),
            hits: V::splat(0.0),
            first: V::splat(f32::INFINITY),
        }
    }

    /// One live sphere: `h` the sum of its excesses (never below 0: a sum of terms
    /// `max(e, 0)`), `t` its largest excess (slabs' clamped at 0, see [`slab_excess`];
    /// lowers `top`), `j` its body index.
    #[inline(always)]
    pub(crate) fn sphere(&mut self, h: V, t: V, j: f32, dv: V, top: &mut V) {
        let hit = h.le(V::splat(0.0));
        self.hits = self.hits.add_where(hit, V::splat(1.0));
        self.first = self.first.min_where(hit, V::splat(j));
        *top = top.min(t);
        self.terms.pair(h.mul_add(V::splat(2.0), dv));
    }

    /// The summed terms, the colliding spheres, the smallest colliding body index.
    #[inline(always)]
    pub(crate) fn finish(self) -> (V, V, V) {
        (self.terms.finish(), self.hits, self.first)
    }
}

/// [`direct`] for an obstacle of `S` slabs, no single planes and no sphere skipped (a
/// box): the slabs held in registers and the loops unrolled; the same operations in
/// the same order, so the same bits.
#[inline(always)]
pub(crate) fn direct_fixed<V: Lanes, const S: usize>(
    cen: &[f32],
    group: usize,
    d: &DirectPlanes,
    index: &[f32],
    dv: V,
    top: &mut V,
) -> (V, V, V) {
    let zero = V::splat(0.0);
    let mut slabs = [[zero; 4]; S];
    for (v, p) in slabs.iter_mut().zip(&d.slabs) {
        *v = [
            V::splat(p[0]),
            V::splat(p[1]),
            V::splat(p[2]),
            V::splat(p[3]),
        ];
    }
    let w = V::W;
    let (offs, _) = d.off.as_chunks::<S>();
    let n = index.len();
    let (cen, offs) = (&cen[..n * 3 * w], &offs[..n]);
    let mut sums = DirectSums::new();
    for ((c, off), &j) in cen.chunks_exact(3 * w).zip(offs).zip(index) {
        fetch_ahead(c, group, w);
        let (cx, cy, cz) = (V::load(c), V::load(&c[w..]), V::load(&c[2 * w..]));
        let mut e = [zero; S];
        for s in 0..S {
            e[s] = slab_excess(slabs[s], cx, cy, cz, off[s]);
        }
        // as `direct` sums them: 0 + e is e and max(-inf, e) is e
        let (mut h, mut t) = (e[0], e[0]);
        for v in &e[1..] {
            h = h.add(*v);
            t = t.max(*v);
        }
        sums.sphere(h, t, j, dv, top);
    }
    sums.finish()
}

/// Direct sphere `k`'s centre in this lane group (`x`, `y`, `z`), the same sphere's
/// lines in later groups asked for ([`fetch_ahead`]; `group`: floats a lane group, 0: none).
#[inline(always)]
pub(crate) fn centre<V: Lanes>(cen: &[f32], group: usize, k: usize) -> (V, V, V) {
    let w = V::W;
    let c = &cen[k * 3 * w..(k + 1) * 3 * w];
    fetch_ahead(c, group, w);
    (V::load(c), V::load(&c[w..]), V::load(&c[2 * w..]))
}

/// Ask for the lines of one kept sphere centre (`c`: its `x`, `y`, `z`, `w` lanes
/// each) [`PREFETCH_GROUPS`] lane groups of `group` floats on into L1 and
/// [`PREFETCH_L2_GROUPS`] on into L2; nothing when `group` is 0.
#[inline(always)]
pub(crate) fn fetch_ahead(c: &[f32], group: usize, w: usize) {
    for a in 0..3 {
        fetch_line_ahead(c.as_ptr().wrapping_add(a * w), group);
    }
}

/// A slab's excess over a sphere at `(cx, cy, cz)`, 0 within: `max(|n . c - m| - (w +
/// r), 0)` (slab `[nx, ny, nz, -m]`, `a = w + r`; see [`DirectPlanes`]), by
/// [`Lanes::excess`] (two operations after the dot product on AVX-512). A sphere's
/// clearance term takes the largest of these clamped excesses where the reference
/// takes the largest excess: the same clearance, which is clamped at 0 in the end.
#[inline(always)]
pub(crate) fn slab_excess<V: Lanes>(p: [V; 4], cx: V, cy: V, cz: V, a: f32) -> V {
    p[0].mul_add(cx, p[1].mul_add(cy, p[2].mul_add(cz, p[3])))
        .excess(V::splat(a))
}
