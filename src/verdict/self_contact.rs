//! The arm against itself: every checked pair of links ([`crate::robot::SelfPairs`])
//! at every step of a row, decided on the links' convex hulls.
//!
//! Cheap where nothing is near, in three stages per (step, pair):
//! 1. the links' bounding balls, moved by the row's packed frame poses: apart, and the
//!    pair is clear, and stays clear until its links can have travelled the gap (a
//!    bound from how far their frames moved and turned, found by bisection);
//! 2. the pair's last exact distance: clear until the links can have travelled it, and
//!    between, while one can have moved less than it relative to the other (from the
//!    packed poses);
//! 3. FK of the step's joints in f64, then per hull pair their balls, then GJK.
//!
//! Stages 1 and 2 only ever clear a pair with [`PACKED_POSE_SLACK`] to spare for the
//! packed poses' rounding, so a contact is never missed; stage 3 is exact.

use nalgebra::{Matrix3, Vector3};

use super::PACKED_POSE_SLACK;
use crate::batch::PackedPose;
use crate::cost::SelfHit;
use crate::geometry::hulls_distance;
use crate::robot::{ChainData, SelfLink};
use crate::scene::Scene;

/// What one row's self-collision check did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SelfStats {
    /// (step, pair)s whose link balls were asked.
    pub ball_tests: u64,
    /// (step, pair)s that stages 1 and 2 could not clear.
    pub pairs: u64,
    /// Hull pairs decided by GJK.
    pub hull_tests: u64,
}

/// A pair's exact distance at some step, and the relative pose (frame of the first
/// link in the frame of the second, from the packed poses) it was had at.
#[derive(Debug, Clone, Copy)]
pub(super) struct Anchor {
    pub(super) rotation: Matrix3<f64>,
    pub(super) translation: Vector3<f64>,
    pub(super) distance: f64,
}

/// A packed pose as a rotation and a translation, f64.
pub(super) fn widened(p: &PackedPose) -> (Matrix3<f64>, Vector3<f64>) {
    let r = p.rows.map(|row| row.map(|v| v as f64));
    (
        Matrix3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        ),
        Vector3::new(r[0][3], r[1][3], r[2][3]),
    )
}

/// `b_from_a` from the poses `world_from_a` and `world_from_b`.
pub(super) fn relative(
    (ra, ta): (Matrix3<f64>, Vector3<f64>),
    (rb, tb): (Matrix3<f64>, Vector3<f64>),
) -> (Matrix3<f64>, Vector3<f64>) {
    let rbt = rb.transpose();
    (rbt * ra, rbt * (ta - tb))
}

impl Anchor {
    /// Is the pair still clear at relative pose `rel` of the first body in the
    /// second's frame ([`Anchor::moved`])? `Some(margin)`: clear, with `margin` (m) to
    /// spare.
    pub(super) fn clears(
        &self,
        rel: &(Matrix3<f64>, Vector3<f64>),
        ball: (&Vector3<f64>, f64),
    ) -> Option<f64> {
        let margin = self.distance - self.moved(rel, ball);
        (margin > 0.0).then_some(margin)
    }

    /// How far (m) any point of the first body can have moved relative to the second
    /// since the anchor, at relative pose `(r, t)`: the first body's points lie within
    /// `radius` of `centre` (its own frame), each moved by at most
    /// `|dR| radius + |d(centre)|`, plus the packed poses' slack at both steps.
    pub(super) fn moved(
        &self,
        (r, t): &(Matrix3<f64>, Vector3<f64>),
        (centre, radius): (&Vector3<f64>, f64),
    ) -> f64 {
        let moved_centre = (r * centre + t) - (self.rotation * centre + self.translation);
        let turn = (r - self.rotation).norm();
        moved_centre.norm() + turn * radius + 4.0 * PACKED_POSE_SLACK
    }
}

/// A lower bound (m) on the distance between links `a` and `b`, exact where their hull
/// balls meet (GJK); 0 in contact. `data` holds the step's moving frames.
fn pair_distance(
    scene: &Scene,
    (a, b): (&SelfLink, &SelfLink),
    data: &ChainData,
    stats: &mut SelfStats,
) -> f64 {
    let (la, lb) = (&scene.chain.links[a.link], &scene.chain.links[b.link]);
    let pa = super::world_from_link(scene, la, data);
    let pb = super::world_from_link(scene, lb, data);
    let mut least = f64::INFINITY;
    for (ha, (ca, ra)) in la.hulls.iter().zip(&a.hull_balls) {
        let ca = (pa * nalgebra::Point3::from(*ca)).coords;
        for (hb, (cb, rb)) in lb.hulls.iter().zip(&b.hull_balls) {
            let cb = (pb * nalgebra::Point3::from(*cb)).coords;
            let gap = (ca - cb).norm() - ra - rb;
            let d = if gap > 0.0 {
                gap
            } else {
                stats.hull_tests += 1;
                hulls_distance(&ha.hull, &pa, &hb.hull, &pb)
            };
            least = least.min(d);
            if least <= 0.0 {
                return 0.0;
            }
        }
    }
    least
}

/// Per frame and step of a row, prefix sums of how far its origin moved and how far
/// its rotation turned (the Frobenius norm of the change), step by step since step 0:
/// a point of a link within `reach` (m) of its frame's origin has moved at most
/// `origin + reach * turn` between two steps.
pub(crate) struct Travel {
    pub(super) steps: usize,
    frames: usize,
    /// `[k * frames + f]`: (origin travel, m; turn).
    sums: Vec<(f64, f64)>,
}

/// The first step in `from..steps` at which the non-decreasing `f` reaches `until`
/// (`steps` when none), by bisection.
pub(super) fn first_reaching(
    from: usize,
    steps: usize,
    until: f64,
    f: impl Fn(usize) -> f64,
) -> usize {
    let (mut lo, mut hi) = (from, steps);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if f(mid) < until {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

impl Travel {
    pub(crate) fn new(row: &[PackedPose], frames: usize, steps: usize) -> Self {
        let mut sums = vec![(0.0, 0.0); steps * frames];
        for k in 1..steps {
            for f in 0..frames {
                let (now, before) = (&row[k * frames + f].rows, &row[(k - 1) * frames + f].rows);
                let (mut dt, mut dr) = (0.0f32, 0.0f32);
                for (r, q) in now.iter().zip(before) {
                    dt += (r[3] - q[3]) * (r[3] - q[3]);
                    for j in 0..3 {
                        dr += (r[j] - q[j]) * (r[j] - q[j]);
                    }
                }
                let (t0, r0) = sums[(k - 1) * frames + f];
                // f32 rounding of the differences, many times over
                let (dt, dr) = (dt.sqrt() as f64, dr.sqrt() as f64);
                sums[k * frames + f] =
                    (t0 + dt * (1.0 + 1e-5) + 1e-7, r0 + dr * (1.0 + 1e-5) + 1e-7);
            }
        }
        Travel {
            steps,
            frames,
            sums,
        }
    }

    /// How far (m) any point of link `l` can have moved from step 0 to step `k`:
    /// non-decreasing in `k`.
    pub(super) fn at(&self, l: &SelfLink, k: usize) -> f64 {
        let (t, r) = self.sums[k * self.frames + l.frame];
        t + r * l.reach
    }

    /// How far (m) any point of `a` and any point of `b` together can have moved from
    /// step 0 to step `k`: non-decreasing in `k`.
    fn of(&self, a: &SelfLink, b: &SelfLink, k: usize) -> f64 {
        self.at(a, k) + self.at(b, k)
    }

    /// The first step from `from` at which [`Travel::of`] reaches `until` (`steps`
    /// when none).
    fn first_reaching(&self, a: &SelfLink, b: &SelfLink, from: usize, until: f64) -> usize {
        first_reaching(from, self.steps, until, |k| self.of(a, b, k))
    }
}

/// The steps of a row found in contact, and the first contact: (step, who), `who`
/// whatever the check names it by.
pub(super) struct Contacts {
    pub(super) at: Vec<bool>,
    pub(super) first: Option<(usize, usize)>,
}

impl Contacts {
    pub(super) fn new(steps: usize) -> Self {
        Self {
            at: vec![false; steps],
            first: None,
        }
    }

    /// Step `k` is in contact, by `who`; the first contact is the smallest step's.
    pub(super) fn mark(&mut self, k: usize, who: usize) {
        self.at[k] = true;
        if self.first.is_none_or(|f| k < f.0) {
            self.first = Some((k, who));
        }
    }

    /// Steps in contact.
    pub(super) fn samples(&self) -> u64 {
        self.at.iter().filter(|&&c| c).count() as u64
    }
}

/// The self-contact of one row: `row` its packed poses (`steps x frames`), `q` its
/// joints (`steps x dof`), `travel` its frames' travel ([`Travel::new`]). `None`: no
/// checked pair touches at any step.
///
/// Pair by pair, over the steps: where the two balls are apart by a gap, or the pair
/// was last at a distance, the next step to ask is the first at which the links can
/// have travelled that far (found by bisection over the summed travel); a step that
/// another pair already put in contact is not asked again.
pub(crate) fn examine(
    scene: &Scene,
    frames: usize,
    row: &[PackedPose],
    q: &[f64],
    data: &mut ChainData,
    travel: &Travel,
) -> (Option<SelfHit>, SelfStats) {
    let sp = &scene.self_pairs;
    let mut stats = SelfStats::default();
    if sp.pairs.is_empty() || frames == 0 {
        return (None, stats);
    }
    let n_dof = scene.chain.dof();
    let steps = row.len() / frames;
    // the first contact: (step, pair)
    let mut contact = Contacts::new(steps);
    let slack = 2.0 * PACKED_POSE_SLACK;
    for (pi, &(x, y)) in sp.pairs.iter().enumerate() {
        let (a, b) = (&sp.links[x as usize], &sp.links[y as usize]);
        let reach = a.radius + b.radius + slack;
        let mut anchor: Option<Anchor> = None;
        let mut k = 0;
        while k < steps {
            let poses = &row[k * frames..(k + 1) * frames];
            let ca = Vector3::from(poses[a.frame].apply(a.centre.into()));
            let cb = Vector3::from(poses[b.frame].apply(b.centre.into()));
            let gap = (ca - cb).norm() - reach;
            stats.ball_tests += 1;
            if gap > 0.0 {
                k = travel.first_reaching(a, b, k + 1, travel.of(a, b, k) + gap);
                continue;
            }
            if contact.at[k] {
                k += 1;
                continue;
            }
            let rel = relative(widened(&poses[a.frame]), widened(&poses[b.frame]));
            if let Some(margin) = anchor.and_then(|an| an.clears(&rel, (&a.centre, a.radius))) {
                // clear here, and until the links can have travelled the margin
                k = travel.first_reaching(a, b, k + 1, travel.of(a, b, k) + margin);
                continue;
            }
            stats.pairs += 1;
            scene
                .chain
                .forward_moving(&q[k * n_dof..(k + 1) * n_dof], data);
            let d = pair_distance(scene, (a, b), data, &mut stats);
            if d <= 0.0 {
                contact.mark(k, pi);
                anchor = None;
                k += 1;
                continue;
            }
            anchor = Some(Anchor {
                rotation: rel.0,
                translation: rel.1,
                distance: d,
            });
            // no point of either link can close the distance before this (the
            // packed poses' slack at both ends taken off)
            k = travel.first_reaching(a, b, k + 1, travel.of(a, b, k) + d - 2.0 * slack);
        }
    }
    let hit = contact.first.map(|(k, pi)| {
        let (x, y) = sp.pairs[pi];
        SelfHit {
            samples: contact.samples(),
            step: k as u32,
            link: sp.links[y as usize].link as u32,
            other: sp.links[x as usize].link as u32,
        }
    });
    (hit, stats)
}
