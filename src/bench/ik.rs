//! `bench ik`: single-pose cold and warm IK, 100-sample trajectories, hard
//! trajectories (tracker lost, search) and the reach bound, on the Panda.

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::ik::{self, IkData, IkParams};
use crate::rng::Rng;
use crate::robot::Chain;

use super::{Timing, summarize};

/// `bench ik` sizes.
#[derive(Debug, Clone, Serialize)]
pub struct IkBenchOptions {
    /// Random configurations (TRAC-IK's method uses 10,000).
    pub samples: usize,
    /// Trajectories of 100 samples for the one-core figure.
    pub trajectories: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for IkBenchOptions {
    fn default() -> Self {
        Self {
            samples: 10_000,
            trajectories: 500,
            seed: 7,
        }
    }
}

/// `bench ik` results.
#[derive(Debug, Clone, Serialize)]
pub struct IkBenchReport {
    pub chain: String,
    pub cold_success_percent: f64,
    pub cold: Timing,
    pub cold_mean_restarts: f64,
    pub warm_success_percent: f64,
    pub warm: Timing,
    pub trajectory_samples: usize,
    pub trajectory_success_percent: f64,
    pub trajectory_one_core: Timing,
    /// One trajectory at a time, one core (the latency of one).
    pub ik_samples_per_s_one_core: f64,
    /// Eight trajectories side by side in vector lanes, one core (as the sweep tracks).
    pub ik_samples_per_s_one_core_lanes: f64,
    /// Eight at a time in lanes, every core.
    pub ik_samples_per_s_all_cores: f64,
    pub threads: usize,
    /// Hard trajectories: 60-sample Cartesian lines with large turns, solved from the
    /// middle of the limits. How many the tracker alone loses, how many of those the
    /// search over the self-motion saves, and the time per lost trajectory (one core,
    /// search included) against a tracked one.
    pub hard: HardIkReport,
    /// Single poses anywhere near the arm, many out of reach: what a reachable one,
    /// one the reach bound proves out of reach, and one out of reach that it does not
    /// prove cost (200 restarts, as a trajectory's first pose).
    pub reach: ReachReport,
}

/// `bench ik`'s poses near and out of reach (see [`IkBenchReport::reach`]).
#[derive(Debug, Clone, Serialize)]
pub struct ReachReport {
    pub poses: usize,
    pub reachable: usize,
    /// Out of reach, proved so by the closed form's bound (no restarts).
    pub proved: usize,
    /// Not solved and not proved: every restart spent.
    pub unproved: usize,
    /// Mean time (µs, one core) of a solved pose.
    pub reachable_mean_us: f64,
    /// Mean time (µs) of a proved one.
    pub proved_mean_us: f64,
    /// Mean time (µs) of an unsolved, unproved one.
    pub unproved_mean_us: f64,
    /// Mean time (µs) of the proved ones with the bound off (`reach_bound = false`).
    pub proved_without_bound_mean_us: f64,
}

/// `bench ik`'s hard trajectories (see [`IkBenchReport::hard`]).
#[derive(Debug, Clone, Serialize)]
pub struct HardIkReport {
    pub trajectories: usize,
    pub first_pose_solved: usize,
    pub tracker_lost: usize,
    pub search_found: usize,
    /// Mean time (ms, one core) of a trajectory the tracker loses, search included.
    pub lost_mean_ms: f64,
    /// The search's share of it.
    pub search_mean_ms: f64,
    /// Mean time (ms) of a trajectory the tracker follows.
    pub tracked_mean_ms: f64,
}

/// Seeded hard trajectories for `bench ik`: lines in the Panda's workspace turning up to
/// 2.5 rad about each axis.
pub fn hard_trajectories(n: usize, seed: u64) -> Vec<Vec<crate::robot::Pose>> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let mut v = |lo: f64, hi: f64| rng.uniform(lo, hi);
            let a = [v(0.3, 0.6), v(-0.3, 0.3), v(0.1, 0.6)];
            let b = [v(0.3, 0.6), v(-0.3, 0.3), v(0.1, 0.6)];
            let r0 = [v(-3.0, 3.0), v(-1.0, 1.0), v(-3.0, 3.0)];
            let turn = [v(-2.5, 2.5), v(-1.5, 1.5), v(-2.5, 2.5)];
            (0..60)
                .map(|k| {
                    let t = k as f64 / 59.0;
                    crate::robot::Pose::from_parts(
                        nalgebra::Translation3::new(
                            a[0] + (b[0] - a[0]) * t,
                            a[1] + (b[1] - a[1]) * t,
                            a[2] + (b[2] - a[2]) * t,
                        ),
                        nalgebra::Rotation3::from_euler_angles(
                            r0[0] + turn[0] * t,
                            r0[1] + turn[1] * t,
                            r0[2] + turn[2] * t,
                        ),
                    )
                })
                .collect()
        })
        .collect()
}

fn hard_bench(chain: &Chain, n: usize, seed: u64, data: &mut IkData) -> HardIkReport {
    let trajs = hard_trajectories(n, seed);
    let off = IkParams {
        search: None,
        ..IkParams::default()
    };
    let sp = crate::ik::SearchParams::default();
    let mid = chain.mid_configuration();
    let (mut first, mut lost, mut found) = (0, 0, 0);
    let (mut lost_s, mut search_s, mut tracked_s, mut tracked) = (0.0, 0.0, 0.0, 0usize);
    for poses in &trajs {
        let s = Instant::now();
        let r = ik::solve(chain, &off, &poses[0], &mid, data);
        if !r.converged {
            continue;
        }
        first += 1;
        let tracked_r = ik::follow(chain, &off, poses, &r.q, data);
        let t_track = s.elapsed().as_secs_f64();
        if tracked_r.is_ok() {
            tracked += 1;
            tracked_s += t_track;
            continue;
        }
        lost += 1;
        let s2 = Instant::now();
        found += crate::ik::search_path(chain, &off, &sp, poses, &r.q, data).is_ok() as usize;
        let t_search = s2.elapsed().as_secs_f64();
        search_s += t_search;
        lost_s += t_track + t_search;
    }
    HardIkReport {
        trajectories: n,
        first_pose_solved: first,
        tracker_lost: lost,
        search_found: found,
        lost_mean_ms: 1e3 * lost_s / lost.max(1) as f64,
        search_mean_ms: 1e3 * search_s / lost.max(1) as f64,
        tracked_mean_ms: 1e3 * tracked_s / tracked.max(1) as f64,
    }
}

/// Poses with the tip uniform in a ball of 1 m about the shoulder (above the floor) at
/// random orientations, each solved from the middle of the limits with the default
/// 200 restarts, and the proved ones again with the bound off.
fn reach_bench(chain: &Chain, n: usize, seed: u64, data: &mut IkData) -> ReachReport {
    let mut rng = Rng::new(seed ^ 0x2EAC_4B0D);
    let mid = chain.mid_configuration();
    let on = IkParams::default();
    let off = IkParams {
        reach_bound: false,
        ..IkParams::default()
    };
    let (mut reachable, mut proved, mut unproved) = (0usize, 0usize, 0usize);
    let (mut t_ok, mut t_proved, mut t_unproved, mut t_off) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..n {
        let t = loop {
            let v = [
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            ];
            if v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= 1.0 && v[2] > -0.3 {
                break nalgebra::Vector3::new(v[0], v[1], 0.333 + v[2]);
            }
        };
        let axis = nalgebra::Vector3::new(
            rng.uniform(-3.1, 3.1),
            rng.uniform(-3.1, 3.1),
            rng.uniform(-3.1, 3.1),
        );
        let target = crate::robot::Pose::from_parts(
            nalgebra::Translation3::from(t),
            nalgebra::Rotation3::new(axis),
        );
        let s = Instant::now();
        let r = ik::solve(chain, &on, &target, &mid, data);
        let dt = s.elapsed().as_secs_f64() * 1e6;
        if r.converged {
            reachable += 1;
            t_ok += dt;
        } else if r.out_of_reach.is_some() {
            proved += 1;
            t_proved += dt;
            let s = Instant::now();
            std::hint::black_box(ik::solve(chain, &off, &target, &mid, data));
            t_off += s.elapsed().as_secs_f64() * 1e6;
        } else {
            unproved += 1;
            t_unproved += dt;
        }
    }
    let mean = |t: f64, k: usize| t / k.max(1) as f64;
    ReachReport {
        poses: n,
        reachable,
        proved,
        unproved,
        reachable_mean_us: mean(t_ok, reachable),
        proved_mean_us: mean(t_proved, proved),
        unproved_mean_us: mean(t_unproved, unproved),
        proved_without_bound_mean_us: mean(t_off, proved),
    }
}

fn random_q(chain: &Chain, rng: &mut Rng, shrink: f64) -> Vec<f64> {
    chain
        .dofs
        .iter()
        .map(|d| {
            let (lo, hi) = d.range();
            let m = shrink * (hi - lo);
            rng.uniform(lo + m, hi - m)
        })
        .collect()
}

/// Seeded TRAC-IK-style benchmark: cold solves from the middle of the limits (5 ms
/// budget, 1e-5 tolerance), warm solves (seed perturbed by 0.05 rad), and
/// 100-sample trajectories on one core and on all cores.
pub fn ik_bench(chain: &Chain, opts: &IkBenchOptions) -> IkBenchReport {
    let mut rng = Rng::new(opts.seed);
    let truth: Vec<Vec<f64>> = (0..opts.samples)
        .map(|_| random_q(chain, &mut rng, 0.0))
        .collect();
    let targets: Vec<_> = truth.iter().map(|q| chain.tip_pose(q)).collect();
    let mid: Vec<f64> = chain.mid_configuration();
    let mut data = IkData::new(chain);

    let cold_p = IkParams {
        tol_position: 1e-5,
        tol_rotation: 1e-5,
        time_budget: Some(0.005),
        max_restarts: usize::MAX,
        ..IkParams::default()
    };
    let mut times = Vec::with_capacity(opts.samples);
    let (mut ok, mut restarts) = (0usize, 0usize);
    for (i, t) in targets.iter().enumerate() {
        let p = IkParams {
            seed: i as u64 + 1,
            ..cold_p.clone()
        };
        let s = Instant::now();
        let r = ik::solve(chain, &p, t, &mid, &mut data);
        times.push(s.elapsed().as_secs_f64() * 1e6);
        ok += r.converged as usize;
        restarts += r.restarts;
    }
    let cold = summarize(times);

    let warm_p = IkParams {
        max_restarts: 0,
        ..IkParams::default()
    };
    let mut times = Vec::with_capacity(opts.samples);
    let mut wok = 0usize;
    for (q, t) in truth.iter().zip(&targets) {
        let seed: Vec<f64> = q.iter().map(|v| v + rng.uniform(-0.05, 0.05)).collect();
        let s = Instant::now();
        let r = ik::solve(chain, &warm_p, t, &seed, &mut data);
        times.push(s.elapsed().as_secs_f64() * 1e6);
        wok += r.converged as usize;
    }
    let warm = summarize(times);

    // 100-sample trajectories: FK of a joint-space segment of up to 0.3 rad per joint
    let k = 100;
    let make = |rng: &mut Rng| {
        let a = random_q(chain, rng, 0.1);
        let b: Vec<f64> = a.iter().map(|v| v + rng.uniform(-0.3, 0.3)).collect();
        let poses: Vec<_> = (0..k)
            .map(|s| {
                let t = s as f64 / (k - 1) as f64;
                let q: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + t * (y - x)).collect();
                chain.tip_pose(&q)
            })
            .collect();
        (a, poses)
    };
    let trajs: Vec<_> = (0..opts.trajectories).map(|_| make(&mut rng)).collect();
    let tp = IkParams::default();
    let mut times = Vec::with_capacity(trajs.len());
    let mut tok = 0usize;
    for (a, poses) in &trajs {
        let s = Instant::now();
        let r = ik::follow(chain, &tp, poses, a, &mut data);
        times.push(s.elapsed().as_secs_f64() * 1e6);
        tok += r.is_ok() as usize;
    }
    let one = summarize(times);
    // as the sweep tracks: eight trajectories side by side in vector lanes
    let lanes = |d: &mut IkData, group: &[(Vec<f64>, Vec<crate::robot::Pose>)]| {
        let targets: Vec<&[crate::robot::Pose]> = group.iter().map(|(_, t)| t.as_slice()).collect();
        let q0: Vec<&[f64]> = group.iter().map(|(a, _)| a.as_slice()).collect();
        ik::follow_lanes(chain, &tp, &targets, &q0, d, None)
            .iter()
            .filter(|r| r.is_ok())
            .count()
    };
    let s = Instant::now();
    let solved: usize = trajs
        .chunks(crate::math::real::LANES)
        .map(|g| lanes(&mut data, g))
        .sum();
    let lanes_one_s = s.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let reps = 4;
    let s = Instant::now();
    let solved = solved
        + (0..reps)
            .into_par_iter()
            .flat_map_iter(|_| trajs.chunks(crate::math::real::LANES))
            .map_init(|| IkData::new(chain), lanes)
            .sum::<usize>();
    let all_s = s.elapsed().as_secs_f64();
    std::hint::black_box(solved);
    let hard = hard_bench(chain, opts.trajectories.min(400), opts.seed, &mut data);
    let reach = reach_bench(chain, opts.trajectories.min(400), opts.seed, &mut data);
    IkBenchReport {
        hard,
        reach,
        chain: format!("{} -> {} ({} dof)", chain.base, chain.tip, chain.dof()),
        cold_success_percent: 100.0 * ok as f64 / opts.samples.max(1) as f64,
        cold,
        cold_mean_restarts: restarts as f64 / opts.samples.max(1) as f64,
        warm_success_percent: 100.0 * wok as f64 / opts.samples.max(1) as f64,
        warm,
        trajectory_samples: k,
        trajectory_success_percent: 100.0 * tok as f64 / trajs.len().max(1) as f64,
        ik_samples_per_s_one_core: k as f64 / (one.mean_us * 1e-6),
        ik_samples_per_s_one_core_lanes: (trajs.len() * k) as f64 / lanes_one_s,
        trajectory_one_core: one,
        ik_samples_per_s_all_cores: (reps * trajs.len() * k) as f64 / all_s,
        threads,
    }
}
