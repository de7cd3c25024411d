//! Objects of several pieces, by their nearest piece: per sphere the smallest `h` over
//! the pieces, one term per sphere. Before any sphere, every piece is bounded over the
//! whole frame from its bound (the lower and upper bounds of `h` any sphere inside the
//! bound can have); a piece whose lower bound exceeds the smallest upper bound cannot
//! be any sphere's nearest, in any lane, and is not evaluated. The cull is exact: it
//! drops only pieces that change no sphere's minimum.

use super::clusters::{FAR_BELOW, local};
use super::direct::{centre, slab_excess};
use super::tables::{LaneFrame, LaneObstacles};
use crate::cost::cpu::vector::Lanes;

/// What the nearest-piece path keeps between pieces, allocated once per kernel call.
pub(crate) struct PieceScratch<V> {
    /// Per piece: its linear part over the bound (`[ax, ay, az, e, k, slack]`, see
    /// [`bound_pieces`]).
    linear: Vec<[V; 6]>,
    /// Per piece: positive in the lanes where it is culled.
    cand: Vec<V>,
    /// Per piece: still to be bounded (not culled in every lane by a larger bound
    /// around the same spheres).
    live: Vec<bool>,
    /// Per plane: the offset of each lane's best piece, and the bound centre's
    /// projection on the plane's normal (objects whose pieces share their normals).
    best_o: Vec<V>,
    along: Vec<V>,
    /// Per sphere of the frame: the smallest `h` so far (+inf: none yet).
    hmin: Vec<V>,
    /// Per sphere: the first piece (its obstacle index) with `h = 0` (+inf: none).
    hit: Vec<V>,
    /// The planes the frame's bound leaves undecided, `[nx, ny, nz, excess]` in the
    /// frame (lanes without the plane: zero normal, [`FAR_BELOW`]).
    open: Vec<[V; 4]>,
}

impl<V: Lanes> PieceScratch<V> {
    /// Room for objects of up to `pieces` pieces of up to `widest` planes, frames of up
    /// to `spheres` spheres.
    pub(crate) fn new(pieces: usize, widest: usize, spheres: usize) -> Self {
        let zero = V::splat(0.0);
        Self {
            linear: vec![[zero; 6]; pieces],
            cand: vec![zero; pieces],
            live: vec![true; pieces],
            best_o: vec![zero; widest],
            along: vec![zero; widest],
            hmin: vec![zero; spheres],
            hit: vec![zero; spheres],
            open: vec![[zero; 4]; widest],
        }
    }
}

/// One object's per-lane result over a block of spheres: summed terms, colliding
/// spheres, the smallest colliding body index, and the first piece (obstacle index)
/// that sphere collides with (+inf where none).
pub(crate) type PieceTerms<V> = (V, V, V, V);

/// Bound every piece of `first .. first + pieces` over the spheres within `reach` of
/// `cw` (world), and mark in `s.cand` the pieces that can be some sphere's nearest.
///
/// For a sphere at `cw + u` of radius `r` (`|u| + r <= reach`), a piece's `h` is
/// `a . u + e - k r` plus what the planes the bound straddles add, which lies in
/// `[0, slack]`: `a`, `e`, `k` sum the normals, the excesses at `cw` and the count of
/// the planes the bound clears, `slack` sums `sh + reach` over those it straddles. Per
/// lane the piece `q` of least upper bound `e + |a| reach + slack` is taken, and a piece
/// `p` is culled where `(e_p - e_q) - max(|a_p - a_q|, k_p - k_q) reach > slack_q`: then
/// its `h` exceeds `q`'s for every such sphere. Where every piece has the same normals
/// (a tiling, a cloud's boxes) the pieces compare plane by plane instead, which needs no
/// slack.
#[inline(always)]
fn bound_pieces<V: Lanes>(
    s: &mut PieceScratch<V>,
    obstacles: &LaneObstacles,
    (first, pieces): (usize, usize),
    cw: &[V; 3],
    reach: V,
) {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let skips = (first..first + pieces).any(|i| obstacles.skip[i].is_some());
    if !skips
        && obstacles.same_normals[first..first + pieces]
            .iter()
            .all(|&x| x)
    {
        return bound_aligned(s, obstacles, (first, pieces), cw, reach);
    }
    let mut best_m = V::splat(f32::INFINITY);
    let mut best = [zero; 6];
    for p in 0..pieces {
        if !s.live[p] {
            continue;
        }
        let (mut ax, mut ay, mut az) = (zero, zero, zero);
        let (mut e, mut k, mut slack) = (zero, zero, zero);
        for pl in &obstacles.planes[first + p] {
            let (nx, ny, nz) = (V::splat(pl[0]), V::splat(pl[1]), V::splat(pl[2]));
            let sh = nx.mul_add(
                cw[0],
                ny.mul_add(cw[1], nz.mul_add(cw[2], V::splat(-pl[3]))),
            );
            let act = sh.ge(reach);
            ax = ax.add_where(act, nx);
            ay = ay.add_where(act, ny);
            az = az.add_where(act, nz);
            e = e.add_where(act, sh);
            k = k.add_where(act, one);
            slack = slack.add_where(sh.inside(reach), sh.add(reach));
        }
        let norm = ax.mul_add(ax, ay.mul_add(ay, az.mul(az))).sqrt();
        let m = norm.mul_add(reach, e.add(slack));
        let lower = V::lt(m, best_m);
        best_m = V::select(lower, m, best_m);
        let here = [ax, ay, az, e, k, slack];
        for (b, h) in best.iter_mut().zip(here) {
            *b = V::select(lower, h, *b);
        }
        s.linear[p] = here;
    }
    let [bx, by, bz, be, bk, bslack] = best;
    // a piece that skips some sphere is no sphere's stand-in: nothing is culled
    if skips {
        s.cand[..pieces].fill(V::splat(-1.0));
        return;
    }
    for p in 0..pieces {
        if !s.live[p] {
            s.cand[p] = V::splat(1.0);
            continue;
        }
        let [ax, ay, az, e, k, _] = s.linear[p];
        let (dx, dy, dz) = (ax.sub(bx), ay.sub(by), az.sub(bz));
        let dn = dx.mul_add(dx, dy.mul_add(dy, dz.mul(dz))).sqrt();
        // the least of `da . u - dk r` over `|u| + r <= reach` is at `r = 0` or `u = 0`
        let gap = e.sub(be).sub(dn.max(k.sub(bk)).mul(reach));
        // a candidate unless its gap clears the best piece's slack
        s.cand[p] = gap.sub(bslack);
    }
}

/// [`bound_pieces`] for an object whose pieces share their normals: with `t = n . x - r`
/// over the bound (within `reach` of the centre's projection `n . cw`), each plane adds
/// at most `max(n . cw + reach - o, 0)` to a piece's `h`, and `max(t - o_p, 0) - max(t -
/// o_q, 0)` is monotone in `t`, so its least value is at an end: their sum over the
/// planes bounds `h_p - h_q` from below, `q` each lane's piece of least upper bound.
#[inline(always)]
fn bound_aligned<V: Lanes>(
    s: &mut PieceScratch<V>,
    obstacles: &LaneObstacles,
    (first, pieces): (usize, usize),
    cw: &[V; 3],
    reach: V,
) {
    let zero = V::splat(0.0);
    let lead = &obstacles.planes[first];
    let n = lead.len();
    for (t, pl) in s.along.iter_mut().zip(lead) {
        *t = V::splat(pl[0]).mul_add(
            cw[0],
            V::splat(pl[1]).mul_add(cw[1], V::splat(pl[2]).mul(cw[2])),
        );
    }
    let mut best_m = V::splat(f32::INFINITY);
    for p in 0..pieces {
        if !s.live[p] {
            continue;
        }
        let planes = &obstacles.planes[first + p];
        let mut m = zero;
        for (pl, t) in planes.iter().zip(&s.along[..n]) {
            m = m.add(t.add(reach).sub(V::splat(pl[3])).max(zero));
        }
        let lower = V::lt(m, best_m);
        best_m = V::select(lower, m, best_m);
        for (b, pl) in s.best_o[..n].iter_mut().zip(planes) {
            *b = V::select(lower, V::splat(pl[3]), *b);
        }
    }
    for p in 0..pieces {
        if !s.live[p] {
            s.cand[p] = V::splat(1.0);
            continue;
        }
        let mut gap = zero;
        for ((pl, t), oq) in obstacles.planes[first + p]
            .iter()
            .zip(&s.along[..n])
            .zip(&s.best_o[..n])
        {
            let op = V::splat(pl[3]);
            let (lo, hi) = (t.sub(reach), t.add(reach));
            let g_lo = lo.sub(op).max(zero).sub(lo.sub(*oq).max(zero));
            let g_hi = hi.sub(op).max(zero).sub(hi.sub(*oq).max(zero));
            gap = gap.add(g_lo.min(g_hi));
        }
        // culled where positive
        s.cand[p] = gap;
    }
}

/// Fold one piece's `h` per lane into a sphere's running minimum: lanes where the piece
/// is culled (`cand` false) take +inf; the first piece with `h <= 0` is kept.
#[inline(always)]
fn fold<V: Lanes>(hmin: &mut V, hit: &mut V, h: V, cand: V::M, piece: f32) {
    let h = V::select(cand, h, V::splat(f32::INFINITY));
    // pieces come in order: the smallest piece index with h = 0 is the first
    *hit = (*hit).min_where(h.le(V::splat(0.0)), V::splat(piece));
    *hmin = (*hmin).min(h);
}

/// The terms of `n` spheres from their minima (`hmin`, `hit`) and body indices.
#[inline(always)]
fn finish<V: Lanes>(
    s: &PieceScratch<V>,
    index: impl Iterator<Item = f32>,
    dv: V,
    scale: f32,
    clear: &mut V,
) -> PieceTerms<V> {
    let (zero, one, two) = (V::splat(0.0), V::splat(1.0), V::splat(2.0));
    let inf = V::splat(f32::INFINITY);
    let (mut sum, mut hits, mut best_j, mut best_p) = (zero, zero, inf, inf);
    for (k, j) in index.enumerate() {
        let h = s.hmin[k];
        let seen = V::lt(h, inf);
        let hm = h.max(zero);
        sum = sum.add(V::select(seen, hm.mul_add(two, dv).recip(), zero));
        *clear = clear.min(hm.mul(V::splat(scale)));
        let hit = h.le(zero);
        hits = hits.add_where(hit, one);
        // the lowest colliding body index, and its first piece
        let lower = V::lt(V::select(hit, V::splat(j), inf), best_j);
        best_j = V::select(lower, V::splat(j), best_j);
        best_p = V::select(lower, s.hit[k], best_p);
    }
    (sum, hits, best_j, best_p)
}

/// A clustered frame (pose rows `r`, bound centre `cw` in the world) against the
/// object of pieces `first .. first + pieces` (clearance scale `scale`), cluster by
/// cluster: the pieces that can be nearest to some sphere of the cluster
/// ([`bound_pieces`] at the cluster's bound), each decided by that bound (planes it
/// clears fold into one linear function, planes it lies inside drop out), then each
/// sphere's `h` against each, moved into the frame.
#[inline(always)]
pub(crate) fn frame_object<V: Lanes>(
    s: &mut PieceScratch<V>,
    (r, cw): (&[V; 12], &[V; 3]),
    fr: &LaneFrame,
    obstacles: &LaneObstacles,
    (first, pieces, scale): (usize, usize, f32),
    dv: V,
    clear: &mut V,
) -> PieceTerms<V> {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let inf = V::splat(f32::INFINITY);
    let far = V::splat(FAR_BELOW);
    let mut out = (zero, zero, inf, inf);
    // the frame's bound first: a piece it culls in every lane is culled for every
    // cluster (their bounds lie inside it)
    s.live[..pieces].fill(true);
    if fr.clusters.len() > 1 {
        bound_pieces(s, obstacles, (first, pieces), cw, V::splat(fr.reach));
        for p in 0..pieces {
            s.live[p] = V::any(s.cand[p].le(zero));
        }
    }
    for (ci, cl) in fr.clusters.iter().enumerate() {
        if (first..first + pieces).all(|i| obstacles.live[i][fr.first_cluster + ci].0 == 0) {
            continue;
        }
        let m = cl.spheres.len();
        s.hmin[..m].fill(inf);
        s.hit[..m].fill(inf);
        // the cluster's centre in the world: the frame's bound centre moved by R c
        let (c0, c1, c2) = (
            V::splat(cl.centre[0]),
            V::splat(cl.centre[1]),
            V::splat(cl.centre[2]),
        );
        let mut cc = [zero; 3];
        for (a, w) in cc.iter_mut().enumerate() {
            *w = r[a * 4].mul_add(
                c0,
                r[a * 4 + 1].mul_add(c1, r[a * 4 + 2].mul_add(c2, cw[a])),
            );
        }
        let reach = V::splat(cl.reach);
        bound_pieces(s, obstacles, (first, pieces), &cc, reach);
        for p in 0..pieces {
            let cand = s.cand[p].le(zero);
            let i = first + p;
            if !V::any(cand) || obstacles.live[i][fr.first_cluster + ci].0 == 0 {
                continue;
            }
            let skip = obstacles.skip[i].as_deref();
            // the planes the cluster's bound clears summed (normal in the frame, excess
            // at its centre, count); those it straddles listed, in the frame
            let (mut ax, mut ay, mut az) = (zero, zero, zero);
            let (mut e, mut k) = (zero, zero);
            let mut n_open = 0;
            for pl in &obstacles.planes[i] {
                let (nx, ny, nz) = (V::splat(pl[0]), V::splat(pl[1]), V::splat(pl[2]));
                let sh = nx.mul_add(
                    cc[0],
                    ny.mul_add(cc[1], nz.mul_add(cc[2], V::splat(-pl[3]))),
                );
                let act = sh.ge(reach);
                ax = ax.add_where(act, nx);
                ay = ay.add_where(act, ny);
                az = az.add_where(act, nz);
                e = e.add_where(act, sh);
                k = k.add_where(act, one);
                let und = sh.inside(reach);
                if V::any(und) {
                    let nl = local(r, nx, ny, nz);
                    s.open[n_open] = [
                        V::select(und, nl[0], zero),
                        V::select(und, nl[1], zero),
                        V::select(und, nl[2], zero),
                        V::select(und, sh, far),
                    ];
                    n_open += 1;
                }
            }
            let al = local(r, ax, ay, az);
            let nk = k.mul(V::splat(-1.0));
            for (q, u) in cl.spheres.iter().enumerate() {
                if skip.is_some_and(|sk| sk[cl.index[q] as usize]) {
                    continue;
                }
                let (ux, uy, uz, ur) = (
                    V::splat(u[0]),
                    V::splat(u[1]),
                    V::splat(u[2]),
                    V::splat(u[3]),
                );
                let mut h =
                    al[0].mul_add(ux, al[1].mul_add(uy, al[2].mul_add(uz, nk.mul_add(ur, e))));
                for pl in &s.open[..n_open] {
                    let dh = pl[0].mul_add(ux, pl[1].mul_add(uy, pl[2].mul_add(uz, pl[3].sub(ur))));
                    h = h.add(dh.max(zero));
                }
                fold(&mut s.hmin[q], &mut s.hit[q], h, cand, i as f32);
            }
        }
        let index = cl.index.iter().map(|&j| j as f32);
        let t = finish(s, index, dv, scale, clear);
        out = merge(out, t);
    }
    out
}

/// Two blocks' results as one: sums added, the lower first colliding body index kept
/// with its piece.
#[inline(always)]
fn merge<V: Lanes>(a: PieceTerms<V>, b: PieceTerms<V>) -> PieceTerms<V> {
    let lower = V::lt(b.2, a.2);
    (
        a.0.add(b.0),
        a.1.add(b.1),
        V::select(lower, b.2, a.2),
        V::select(lower, b.3, a.3),
    )
}

/// The direct spheres of one frame (`fr`; `cen` their world centres in this lane
/// group, as [`super::kept_values`] lays them out) against the object of pieces
/// `first .. first + pieces`: bounded from the frame's first sphere's centre, then each
/// sphere against the pieces that can be nearest, a box's faces as slabs.
#[inline(always)]
pub(crate) fn direct_object<V: Lanes>(
    s: &mut PieceScratch<V>,
    cen: &[f32],
    fr: &LaneFrame,
    obstacles: &LaneObstacles,
    (first, pieces, scale): (usize, usize, f32),
    dv: V,
    clear: &mut V,
) -> PieceTerms<V> {
    let zero = V::splat(0.0);
    let inf = V::splat(f32::INFINITY);
    let n = fr.direct.len();
    let d0 = fr.direct_first;
    s.hmin[..n].fill(inf);
    s.hit[..n].fill(inf);
    let (cx, cy, cz) = centre::<V>(cen, 0, d0);
    let reach = V::splat(fr.direct_reach);
    s.live[..pieces].fill(true);
    bound_pieces(s, obstacles, (first, pieces), &[cx, cy, cz], reach);
    for p in 0..pieces {
        let cand = s.cand[p].le(zero);
        if !V::any(cand) {
            continue;
        }
        let i = first + p;
        let d = &obstacles.direct[i];
        let np = d.slabs.len() + d.singles.len();
        for q in 0..n {
            let k = d0 + q;
            if d.skip.as_ref().is_some_and(|sk| sk[k]) {
                continue;
            }
            let (cx, cy, cz) = centre::<V>(cen, 0, k);
            let off = &d.off[k * np..(k + 1) * np];
            let mut h = zero;
            for (pl, a) in d.slabs.iter().zip(off) {
                let pl = [
                    V::splat(pl[0]),
                    V::splat(pl[1]),
                    V::splat(pl[2]),
                    V::splat(pl[3]),
                ];
                h = h.add(slab_excess(pl, cx, cy, cz, *a));
            }
            for (pl, o) in d.singles.iter().zip(&off[d.slabs.len()..]) {
                let e = V::splat(pl[0]).mul_add(
                    cx,
                    V::splat(pl[1]).mul_add(cy, V::splat(pl[2]).mul_add(cz, V::splat(*o))),
                );
                h = h.add(e.max(zero));
            }
            fold(&mut s.hmin[q], &mut s.hit[q], h, cand, i as f32);
        }
    }
    let index = (0..n).map(|q| obstacles.direct_index[d0 + q]);
    finish(s, index, dv, scale, clear)
}
