//! Frames of more spheres than the direct path takes: per (frame, obstacle) the planes
//! the frame's bound decides, then per cluster the planes its own bound decides, then
//! per sphere what is left.

use super::tables::{LaneCluster, LaneFrame};
use crate::cost::cpu::vector::Lanes;

/// Planes of one block, per lane: normal in the frame, excess at a bound's centre;
/// lanes without the plane hold a zero normal and [`FAR_BELOW`]. Each list is as long
/// as the largest obstacle's plane list, allocated once per row: the hot loops make
/// no calls (a call would spill every vector register).
pub(crate) struct PlaneLists<V> {
    /// Left undecided by the frame's bound.
    frame: Vec<[V; 4]>,
    /// Left undecided by a cluster's bound.
    cluster: Vec<[V; 4]>,
    /// Undecided by the frame's bound, wholly outside by the cluster's.
    outside: Vec<[V; 4]>,
}

impl<V: Lanes> PlaneLists<V> {
    /// Lists of `widest` planes (the largest obstacle's).
    pub(crate) fn new(widest: usize) -> Self {
        let blank = [V::splat(0.0); 4];
        Self {
            frame: vec![blank; widest],
            cluster: vec![blank; widest],
            outside: vec![blank; widest],
        }
    }
}

/// Stands for "no plane" in a plane list: its excess is never positive and never the
/// largest.
pub(crate) const FAR_BELOW: f32 = -1e30;

/// One obstacle's planes (in the world), its clusters' (live spheres, first live index,
/// any skipped), and its skip flags per body index.
type ObstacleLists<'a> = (&'a [[f32; 4]], &'a [(u32, f32, bool)], Option<&'a [bool]>);

/// One frame against one obstacle, per lane: the planes its bound decides, then each
/// live cluster ([`cluster_against`]); `(sum, hits, first)` over its spheres. `r`: the
/// frame's pose per lane (row-major 3x4), `cw`: its bound's world centre.
#[inline(always)]
pub(crate) fn frame_against<V: Lanes>(
    s: &mut PlaneLists<V>,
    (r, cw): (&[V; 12], &[V; 3]),
    fr: &LaneFrame,
    (planes, live, skip): ObstacleLists<'_>,
    dv: V,
    clear: &mut V,
) -> (V, V, V) {
    let zero = V::splat(0.0);
    let one = V::splat(1.0);
    let inf = V::splat(f32::INFINITY);
    let far = V::splat(FAR_BELOW);
    let reach = V::splat(fr.reach);
    // per lane: the planes the frame's bound lies wholly outside summed
    // (normal, excess at the centre, count), the largest such excess at the
    // bound; the planes it straddles listed
    let (mut ax, mut ay, mut az) = (zero, zero, zero);
    let (mut e0, mut k) = (zero, zero);
    let mut top0 = V::splat(f32::NEG_INFINITY);
    let mut n_frame = 0;
    for p in planes {
        let (nx, ny, nz) = (V::splat(p[0]), V::splat(p[1]), V::splat(p[2]));
        let sh = nx.mul_add(cw[0], ny.mul_add(cw[1], nz.mul_add(cw[2], V::splat(-p[3]))));
        let act = sh.ge(reach);
        ax = ax.add_where(act, nx);
        ay = ay.add_where(act, ny);
        az = az.add_where(act, nz);
        e0 = e0.add_where(act, sh);
        k = k.add_where(act, one);
        top0 = top0.max_where(act, sh.sub(reach));
        let und = sh.inside(reach);
        if V::any(und) {
            let nl = local(r, nx, ny, nz);
            s.frame[n_frame] = [
                V::select(und, nl[0], zero),
                V::select(und, nl[1], zero),
                V::select(und, nl[2], zero),
                V::select(und, sh, far),
            ];
            n_frame += 1;
        }
    }
    let al = local(r, ax, ay, az);

    let floor0 = top0.max(zero);
    let lin = FrameLinear {
        al,
        e0,
        k,
        top0,
        floor0,
        n_frame,
    };
    let mut sum = zero;
    let mut hits = zero;
    let mut first_j = inf;
    for (ci, cl) in fr.clusters.iter().enumerate() {
        let cl_live = live[fr.first_cluster + ci];
        if cl_live.0 == 0 {
            continue;
        }
        let (t, h, f) = cluster_against(s, &lin, cl, cl_live, skip, dv, clear);
        sum = sum.add(t);
        hits = hits.add(h);
        first_j = first_j.min(f);
    }
    (sum, hits, first_j)
}

/// A frame's linear part against one obstacle, per lane: the planes its bound lies
/// wholly outside summed (normal in the frame, excess at the bound's centre, count),
/// the largest such excess at the bound and its floor; `n_frame` planes it straddles
/// listed in [`PlaneLists::frame`].
#[derive(Clone, Copy)]
pub(crate) struct FrameLinear<V> {
    al: [V; 3],
    e0: V,
    k: V,
    top0: V,
    floor0: V,
    n_frame: usize,
}

/// One cluster of a frame against one obstacle, per lane: its spheres' summed terms,
/// collisions and first colliding body index (`(sum, hits, first)`), lowering `clear`
/// where a sphere's clearance can. `live`: the cluster's (live spheres, first live
/// index, any skipped); `skip`: the obstacle's skip flags per body index.
#[inline(always)]
pub(crate) fn cluster_against<V: Lanes>(
    s: &mut PlaneLists<V>,
    lin0: &FrameLinear<V>,
    cl: &LaneCluster,
    live: (u32, f32, bool),
    skip: Option<&[bool]>,
    dv: V,
    clear: &mut V,
) -> (V, V, V) {
    let FrameLinear {
        al,
        e0,
        k,
        top0,
        floor0,
        n_frame,
    } = *lin0;
    let zero = V::splat(0.0);
    let one = V::splat(1.0);
    let two = V::splat(2.0);
    let inf = V::splat(f32::INFINITY);
    let far = V::splat(FAR_BELOW);
    let mut hits = zero;
    let mut first_j = inf;
    let (live, first_live, any_skip) = live;
    let cc = [
        V::splat(cl.centre[0]),
        V::splat(cl.centre[1]),
        V::splat(cl.centre[2]),
    ];
    // the linear part at the cluster's centre
    let (mut bx, mut by, mut bz) = (al[0], al[1], al[2]);
    let mut e = al[0].mul_add(cc[0], al[1].mul_add(cc[1], al[2].mul_add(cc[2], e0)));
    let mut kc = k;
    // a lower bound on each sphere's clearance term
    let mut floor = floor0;
    let (mut n_und, mut n_out) = (0, 0);
    // the floor only rises: where it already cannot lower any lane's
    // minimum, neither the floor nor the outside list is kept
    let track = V::any(V::lt(floor0, *clear));
    if n_frame > 0 {
        let rc = V::splat(cl.reach);
        for &[nx, ny, nz, sh] in &s.frame[..n_frame] {
            let shc = nx.mul_add(cc[0], ny.mul_add(cc[1], nz.mul_add(cc[2], sh)));
            // no branches: each list's next slot is written always and
            // kept when some lane needs it (a mispredicted branch per
            // plane would cost more than the writes)
            let act = shc.ge(rc);
            bx = bx.add_where(act, nx);
            by = by.add_where(act, ny);
            bz = bz.add_where(act, nz);
            e = e.add_where(act, shc);
            kc = kc.add_where(act, one);
            if track {
                floor = floor.max_where(act, shc.sub(rc));
                s.outside[n_out] = [
                    V::select(act, nx, zero),
                    V::select(act, ny, zero),
                    V::select(act, nz, zero),
                    V::select(act, shc, far),
                ];
                n_out += V::any(act) as usize;
            }
            let und = shc.inside(rc);
            s.cluster[n_und] = [
                V::select(und, nx, zero),
                V::select(und, ny, zero),
                V::select(und, nz, zero),
                V::select(und, shc, far),
            ];
            n_und += V::any(und) as usize;
        }
    }

    // per-sphere clearance only where it can lower a lane's minimum
    let need_clear = track && V::any(V::lt(floor, *clear));
    if !need_clear {
        n_out = 0;
    }
    // no lane can hit unless some lane has no plane wholly outside
    let can_hit = V::any(kc.le(zero));
    let live_j = |j: usize| !(any_skip && skip.is_some_and(|sk| sk[cl.index[j] as usize]));
    let lin = [bx, by, bz, kc.mul(V::splat(-1.0)), e];
    // the cluster's skip flags, where any of its spheres is skipped
    let cl_skip = any_skip.then_some(skip).flatten();
    let spheres = (&cl.spheres[..], cl_skip, &cl.index[..]);
    if n_und == 0 && n_out == 0 {
        // 2 h + delta = 2 (b . u + e - k r) + delta, never below delta
        let sum = straddled::<V, 0, false>(lin, [], spheres, dv).0;
        // exact: every plane the frame's bound left open is inside this
        // cluster's (or the minimum cannot drop here)
        *clear = clear.min(floor);
        if !can_hit {
            return (sum, zero, inf);
        }
        // lanes inside every plane: every live sphere collides
        let inside = kc.le(zero);
        return (
            sum,
            V::select(inside, V::splat(live as f32), zero),
            V::select(inside, V::splat(first_live), inf),
        );
    }
    if !need_clear && n_und <= 4 {
        // the common straddle: up to four planes and no clearance to
        // track; each sphere in one pass, in registers
        let (c, delta) = (&s.cluster, dv);
        let (t, h, f) = match (n_und, can_hit) {
            (1, false) => straddled::<V, 1, false>(lin, [c[0]], spheres, delta),
            (2, false) => straddled::<V, 2, false>(lin, [c[0], c[1]], spheres, delta),
            (3, false) => straddled::<V, 3, false>(lin, [c[0], c[1], c[2]], spheres, delta),
            (_, false) => straddled::<V, 4, false>(lin, [c[0], c[1], c[2], c[3]], spheres, delta),
            (1, true) => straddled::<V, 1, true>(lin, [c[0]], spheres, delta),
            (2, true) => straddled::<V, 2, true>(lin, [c[0], c[1]], spheres, delta),
            (3, true) => straddled::<V, 3, true>(lin, [c[0], c[1], c[2]], spheres, delta),
            (_, true) => straddled::<V, 4, true>(lin, [c[0], c[1], c[2], c[3]], spheres, delta),
        };
        return (t, h, f);
    }
    // sphere by sphere, each one's sum and largest excess in
    // registers through the planes (the planes' order per sphere is
    // the reference's), its term summed as `straddled` sums them
    // (pairs sharing a reciprocal), so a lane's cost never depends
    // on which path its neighbours needed
    let nk = kc.mul(V::splat(-1.0));
    let (und, out) = (&s.cluster[..n_und], &s.outside[..n_out]);
    let mut terms = PairedSum::new();
    for (j, u) in cl.spheres.iter().enumerate() {
        let mut h = bx.mul_add(
            V::splat(u[0]),
            by.mul_add(
                V::splat(u[1]),
                bz.mul_add(V::splat(u[2]), nk.mul_add(V::splat(u[3]), e)),
            ),
        );
        let mut t = top0;
        if need_clear {
            for p in und {
                let dh = excess(p, u);
                h = h.add(dh.max(zero));
                t = t.max(dh);
            }
            for p in out {
                t = t.max(excess(p, u));
            }
        } else {
            for p in und {
                h = h.add(excess(p, u).max(zero));
            }
        }
        if !live_j(j) {
            continue;
        }
        if can_hit {
            let hit = h.le(zero);
            hits = hits.add_where(hit, one);
            first_j = first_j.min(V::select(hit, V::splat(cl.index[j] as f32), inf));
        }
        if need_clear {
            *clear = clear.min(t.max(zero));
        }
        let term = h.max(zero).mul_add(two, dv);
        if cl_skip.is_some() {
            terms.alone(term);
        } else {
            terms.pair(term);
        }
    }
    (terms.finish(), hits, first_j)
}

/// Terms `2 h + delta` summed as reciprocals, two at a time sharing one ([`add_pair`]),
/// in the order they come.
pub(crate) struct PairedSum<V> {
    acc: V,
    /// The term waiting for its pair.
    pending: Option<V>,
}

impl<V: Lanes> PairedSum<V> {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Self {
            acc: V::splat(0.0),
            pending: None,
        }
    }

    /// The next term, paired with the one before it if that one waits.
    #[inline(always)]
    pub(crate) fn pair(&mut self, term: V) {
        self.pending = match self.pending {
            None => Some(term),
            Some(a) => {
                self.acc = add_pair(self.acc, a, term);
                None
            }
        };
    }

    /// A term summed on its own (no pair), where none waits.
    #[inline(always)]
    pub(crate) fn alone(&mut self, term: V) {
        debug_assert!(self.pending.is_none());
        self.acc = self.acc.add(term.recip());
    }

    /// The sum, a term still waiting taken on its own.
    #[inline(always)]
    pub(crate) fn finish(self) -> V {
        match self.pending {
            Some(a) => self.acc.add(a.recip()),
            None => self.acc,
        }
    }
}

/// A cluster's spheres, its skip flags (where any is set) and its body indices.
pub(crate) type ClusterRecords<'a> = (&'a [[f32; 4]], Option<&'a [bool]>, &'a [u32]);

/// The summed terms of a cluster's live spheres with `K` straddled planes and no
/// clearance to track: `lin = [bx, by, bz, -k, e]` is the linear part (`k`: planes
/// wholly outside), `planes` the straddled ones `[nx, ny, nz, e]`, `(spheres, skip,
/// index)` the cluster's records, the skip flags (where any is set) and body indices.
/// Each sphere's `h` is worked as the reference does (plane by plane, so a sphere
/// inside every plane has `h = 0` exactly) and its term is `1 / (2 max(h, 0) + delta)`.
/// Live spheres are taken two at a time, `1/a + 1/b = (a + b) / (a b)`, one reciprocal
/// per pair (`a b` stays inside f32: `delta >= 1e-6`); the general path sums the same
/// way. With `HIT`, also per lane the spheres that collide (`h <= 0`) and the smallest
/// body index among them (+inf if none).
#[inline(always)]
pub(crate) fn straddled<V: Lanes, const K: usize, const HIT: bool>(
    lin: [V; 5],
    planes: [[V; 4]; K],
    (spheres, skip, index): ClusterRecords,
    dv: V,
) -> (V, V, V) {
    let (zero, one, two, inf) = (
        V::splat(0.0),
        V::splat(1.0),
        V::splat(2.0),
        V::splat(f32::INFINITY),
    );
    let (mut acc, mut hits, mut first) = (zero, zero, inf);
    // one sphere's 2 h + delta (no closure: a closure would not inherit the
    // kernel's target features and every lane operation would become a call)
    macro_rules! term {
        ($j:expr) => {{
            let j = $j;
            let h = sphere_h(&lin, &planes, &spheres[j]);
            if HIT {
                let hit = h.le(zero);
                hits = hits.add_where(hit, one);
                first = first.min(V::select(hit, V::splat(index[j] as f32), inf));
            }
            h.max(zero).mul_add(two, dv)
        }};
    }
    match skip {
        Some(sk) => {
            for j in 0..spheres.len() {
                if !sk[index[j] as usize] {
                    acc = acc.add(term!(j).recip());
                }
            }
        }
        None => {
            let pairs = spheres.len() / 2;
            for j in 0..pairs {
                let a = term!(2 * j);
                let b = term!(2 * j + 1);
                acc = add_pair(acc, a, b);
            }
            if spheres.len() % 2 == 1 {
                acc = acc.add(term!(spheres.len() - 1).recip());
            }
        }
    }
    (acc, hits, first)
}

/// `acc + 1/a + 1/b`, as `(a + b) / (a b)`: one reciprocal for two terms. Every path
/// sums pairs with this, so a lane's cost never depends on the path taken.
#[inline(always)]
pub(crate) fn add_pair<V: Lanes>(acc: V, a: V, b: V) -> V {
    a.add(b).mul_add(a.mul(b).recip(), acc)
}

/// `h = b . u - k r + e + sum_planes max(n . u + e_p - r, 0)` for one sphere `u`
/// (`lin = [bx, by, bz, -k, e]`), as the reference works it.
#[inline(always)]
pub(crate) fn sphere_h<V: Lanes, const K: usize>(
    lin: &[V; 5],
    planes: &[[V; 4]; K],
    u: &[f32; 4],
) -> V {
    let (ux, uy, uz, ur) = (
        V::splat(u[0]),
        V::splat(u[1]),
        V::splat(u[2]),
        V::splat(u[3]),
    );
    let mut h = lin[0].mul_add(
        ux,
        lin[1].mul_add(uy, lin[2].mul_add(uz, lin[3].mul_add(ur, lin[4]))),
    );
    for p in planes {
        let dh = p[0].mul_add(ux, p[1].mul_add(uy, p[2].mul_add(uz, p[3].sub(ur))));
        h = h.add(dh.max(V::splat(0.0)));
    }
    h
}

/// `R^T v`: a world direction `(x, y, z)` in the frame whose pose rows are `r`.
#[inline(always)]
pub(crate) fn local<V: Lanes>(r: &[V; 12], x: V, y: V, z: V) -> [V; 3] {
    [
        r[0].mul_add(x, r[4].mul_add(y, r[8].mul(z))),
        r[1].mul_add(x, r[5].mul_add(y, r[9].mul(z))),
        r[2].mul_add(x, r[6].mul_add(y, r[10].mul(z))),
    ]
}

/// A plane's excess over one sphere: `n . u + e - r` (plane `[nx, ny, nz, e]`).
#[inline(always)]
pub(crate) fn excess<V: Lanes>(p: &[V; 4], u: &[f32; 4]) -> V {
    p[0].mul_add(
        V::splat(u[0]),
        p[1].mul_add(
            V::splat(u[1]),
            p[2].mul_add(V::splat(u[2]), p[3].sub(V::splat(u[3]))),
        ),
    )
}
