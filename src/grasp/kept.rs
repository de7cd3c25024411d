//! The grasps a generator keeps: distinct ones (TCPs within `duplicate_distance` and
//! orientations within `duplicate_angle` are one grasp), those in force closure first
//! when that is preferred.

use std::collections::HashMap;

use nalgebra::{Rotation3, Vector3};

use super::antipodal::{AntipodalParams, SynthesizedGrasp, angle_between};
use crate::robot::Pose;

/// What force closure does to the grasps kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceClosure {
    /// Grasps in force closure first; the others only when too few are found.
    #[default]
    Prefer,
    /// Only grasps in force closure.
    Require,
    /// Grasps in the order found.
    Ignore,
}

impl std::str::FromStr for ForceClosure {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "prefer" => Ok(Self::Prefer),
            "require" => Ok(Self::Require),
            "ignore" => Ok(Self::Ignore),
            o => Err(format!(
                "force closure '{o}': give prefer, require or ignore"
            )),
        }
    }
}

/// Distinct grasps on a grid of `duplicate_distance` cells.
#[derive(Default)]
struct Distinct {
    grasps: Vec<(SynthesizedGrasp, Rotation3<f64>)>,
    grid: HashMap<[i64; 3], Vec<usize>>,
}

impl Distinct {
    fn key(v: &Vector3<f64>, cell: f64) -> [i64; 3] {
        [0, 1, 2].map(|a| (v[a] / cell).floor() as i64)
    }

    /// Whether a grasp at `t` turned `rot` is one of these.
    fn has(&self, t: &Vector3<f64>, rot: &Rotation3<f64>, p: &AntipodalParams) -> bool {
        let cell = p.duplicate_distance.max(1e-6);
        let k = Self::key(t, cell);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let kk = [k[0] + dx, k[1] + dy, k[2] + dz];
                    for &j in self.grid.get(&kk).map_or(&[][..], |v| v) {
                        let (g, r) = &self.grasps[j];
                        if (g.object_from_tcp.translation.vector - t).norm() <= p.duplicate_distance
                            && angle_between(rot, r) <= p.duplicate_angle
                        {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    fn push(&mut self, g: SynthesizedGrasp, rot: Rotation3<f64>, p: &AntipodalParams) {
        let cell = p.duplicate_distance.max(1e-6);
        let k = Self::key(&g.object_from_tcp.translation.vector, cell);
        self.grid.entry(k).or_default().push(self.grasps.len());
        self.grasps.push((g, rot));
    }
}

/// The grasps kept so far.
pub(super) struct Kept<'p> {
    p: &'p AntipodalParams,
    /// Grasps wanted.
    count: usize,
    /// The gripper's `hand_from_tcp`.
    hand_from_tcp: Pose,
    /// In force closure (every grasp with [`ForceClosure::Ignore`]).
    first: Distinct,
    /// The others, with [`ForceClosure::Prefer`].
    spare: Distinct,
}

impl<'p> Kept<'p> {
    /// Keep up to `count` grasps, compared and preferred as `p` says, for a gripper
    /// whose TCP is `hand_from_tcp`.
    pub(super) fn new(p: &'p AntipodalParams, count: usize, hand_from_tcp: Pose) -> Self {
        Kept {
            p,
            count,
            hand_from_tcp,
            first: Distinct::default(),
            spare: Distinct::default(),
        }
    }

    /// Offer a passing grasp (hand rotation `rot`); false when it is a near-duplicate.
    pub(super) fn offer(&mut self, g: SynthesizedGrasp, rot: Rotation3<f64>) -> bool {
        let t = g.object_from_tcp.translation.vector;
        let spare = self.p.force_closure == ForceClosure::Prefer && !g.force_closure;
        let list = if spare {
            &mut self.spare
        } else {
            &mut self.first
        };
        if list.has(&t, &rot, self.p) {
            return false;
        }
        list.push(g, rot, self.p);
        true
    }

    /// Enough grasps kept that no more are needed.
    pub(super) fn full(&self) -> bool {
        self.first.grasps.len() >= self.count
    }

    /// Whether a grasp with its hand at `object_from_hand` (its TCP `hand_from_tcp`
    /// further) would be a near-duplicate of one kept first: no use checking it.
    pub(super) fn has(&self, object_from_hand: &Pose) -> bool {
        let t = object_from_hand * self.hand_from_tcp;
        self.first
            .has(&t.translation.vector, &object_from_hand.rotation, self.p)
    }

    /// Enough grasps kept, spares included.
    pub(super) fn enough(&self) -> bool {
        self.first.grasps.len() + self.spare.grasps.len() >= self.count
    }

    /// How many are in the first list.
    pub(super) fn first_len(&self) -> usize {
        self.first.grasps.len()
    }

    /// At most `count` grasps, named `PREFIX1`, `PREFIX2`, ...: the first list, then
    /// spares that are not near-duplicates of it. Returns the grasps and how many
    /// spares were dropped as such.
    pub(super) fn finish(mut self, prefix: &str) -> (Vec<SynthesizedGrasp>, usize) {
        let count = self.count;
        let mut dropped = 0;
        for (g, rot) in std::mem::take(&mut self.spare.grasps) {
            if self.first.grasps.len() >= count {
                break;
            }
            if self
                .first
                .has(&g.object_from_tcp.translation.vector, &rot, self.p)
            {
                dropped += 1;
                continue;
            }
            self.first.push(g, rot, self.p);
        }
        let mut out: Vec<SynthesizedGrasp> = self
            .first
            .grasps
            .into_iter()
            .take(count)
            .map(|(g, _)| g)
            .collect();
        for (i, g) in out.iter_mut().enumerate() {
            g.name = format!("{prefix}{}", i + 1);
        }
        (out, dropped)
    }
}
