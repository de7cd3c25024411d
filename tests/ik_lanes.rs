//! The lane tracker (`ik::follow_lanes`, eight grasps side by side in f64 vector lanes)
//! against the scalar tracker (`ik::follow`): the same paths bit for bit, the same
//! failures, the same frames handed to the sink, on every instruction set.

mod common;

use postgrasp::cost::cpu::Isa;
use postgrasp::ik::{self, IkData, IkMode, IkParams, TrajectoryResult};
use postgrasp::robot::{Chain, Pose};

/// `Err` naming the first lane whose result differs from the scalar one in any bit.
fn same_bits(scalar: &[TrajectoryResult], lanes: &[TrajectoryResult]) -> Result<(), String> {
    if scalar.len() != lanes.len() {
        return Err(format!("{} results against {}", lanes.len(), scalar.len()));
    }
    for (l, (a, b)) in scalar.iter().zip(lanes).enumerate() {
        match (a, b) {
            (Ok(a), Ok(b)) => {
                if a.len() != b.len() {
                    return Err(format!("lane {l}: {} values against {}", b.len(), a.len()));
                }
                if let Some(i) = (0..a.len()).find(|&i| a[i].to_bits() != b[i].to_bits()) {
                    return Err(format!("lane {l}: value {i} is {} against {}", b[i], a[i]));
                }
            }
            (Err(a), Err(b)) if a == b => {}
            _ => return Err(format!("lane {l}: {b:?} against {a:?}")),
        }
    }
    Ok(())
}

/// Hard trajectories (turning up to 2.5 rad about each axis) with their first poses
/// solved: some are tracked, some lost at some sample.
fn hard_cases(chain: &Chain, p: &IkParams, n: usize) -> Vec<(Vec<Pose>, Vec<f64>)> {
    let mut data = IkData::new(chain);
    let mid = chain.mid_configuration();
    postgrasp::bench::hard_trajectories(n, 21)
        .into_iter()
        .filter_map(|t| {
            let r = ik::solve(chain, p, &t[0], &mid, &mut data);
            r.converged.then_some((t, r.q))
        })
        .collect()
}

/// Every group of up to eight cases through the lanes on `isa`, and the sink's frames
/// checked against FK of the path at every sample.
fn through_lanes(
    chain: &Chain,
    p: &IkParams,
    cases: &[(Vec<Pose>, Vec<f64>)],
    isa: Isa,
) -> Vec<TrajectoryResult> {
    let mut data = IkData::new(chain);
    let mut fk = chain.data();
    let mut out = Vec::new();
    for group in cases.chunks(8) {
        let targets: Vec<&[Pose]> = group.iter().map(|(t, _)| t.as_slice()).collect();
        let q0: Vec<&[f64]> = group.iter().map(|(_, q)| q.as_slice()).collect();
        let mut seen: Vec<Vec<Vec<Pose>>> = vec![Vec::new(); group.len()];
        let mut sink = |l: usize, k: usize, m: ik::Moving<'_>| {
            assert_eq!(seen[l].len(), k, "lane {l} saw sample {k} out of order");
            // packed straight from a lane or from its pose: the same f32 values
            for f in 0..m.len() {
                let from_pose = postgrasp::batch::PackedPose::from_pose(&m.pose(f));
                assert_eq!(m.packed(f), from_pose, "lane {l} sample {k} frame {f}");
            }
            seen[l].push(m.to_poses());
        };
        let results = ik::follow_lanes_on(isa, chain, p, &targets, &q0, &mut data, Some(&mut sink));
        let n = chain.dof();
        for (l, r) in results.iter().enumerate() {
            if let Ok(q) = r {
                assert_eq!(
                    seen[l].len(),
                    q.len() / n,
                    "lane {l}: the sink saw every sample"
                );
                for (k, frames) in seen[l].iter().enumerate() {
                    chain.forward_moving(&q[k * n..(k + 1) * n], &mut fk);
                    assert!(
                        frames.iter().zip(&fk.moving).all(|(a, b)| a == b),
                        "lane {l} sample {k}: the sink's frames are not FK of the path"
                    );
                }
            }
        }
        out.extend(results);
    }
    out
}

fn scalar(chain: &Chain, p: &IkParams, cases: &[(Vec<Pose>, Vec<f64>)]) -> Vec<TrajectoryResult> {
    let mut data = IkData::new(chain);
    cases
        .iter()
        .map(|(t, q0)| ik::follow(chain, p, t, q0, &mut data))
        .collect()
}

fn each_isa(f: impl Fn(Isa)) {
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() {
            eprintln!("note: this CPU lacks {isa:?}; not tested here");
            continue;
        }
        f(isa);
    }
}

#[test]
fn lanes_track_hard_trajectories_as_the_scalar_tracker_does_bit_for_bit() {
    let chain = common::panda();
    let p = IkParams::default();
    let cases = hard_cases(&chain, &p, 60);
    let want = scalar(&chain, &p, &cases);
    let lost = want.iter().filter(|r| r.is_err()).count();
    // the set holds both kinds, so the lanes' hand-over to the scalar tracker is tested
    assert!(
        lost >= 3 && lost + 3 <= want.len(),
        "{lost} of {} lost",
        want.len()
    );
    each_isa(|isa| {
        let got = through_lanes(&chain, &p, &cases, isa);
        same_bits(&want, &got).unwrap_or_else(|e| panic!("{isa:?}: {e}"));
    });
}

#[test]
fn lanes_track_position_only_and_partial_groups_as_the_scalar_tracker_does() {
    let chain = common::panda();
    let p = IkParams {
        mode: IkMode::Position,
        max_joint_step: 0.1,
        ..IkParams::default()
    };
    // 13 cases: a full group and a group of five
    let cases: Vec<_> = hard_cases(&chain, &p, 20).into_iter().take(13).collect();
    assert_eq!(cases.len(), 13);
    let want = scalar(&chain, &p, &cases);
    each_isa(|isa| {
        let got = through_lanes(&chain, &p, &cases, isa);
        same_bits(&want, &got).unwrap_or_else(|e| panic!("{isa:?}: {e}"));
    });
}

#[test]
fn the_comparison_rejects_a_lane_that_is_one_bit_off_or_out_of_place() {
    let chain = common::panda();
    let p = IkParams::default();
    let cases = hard_cases(&chain, &p, 12);
    let want = scalar(&chain, &p, &cases);
    let got = through_lanes(&chain, &p, &cases, Isa::Portable);
    assert!(same_bits(&want, &got).is_ok());
    let ok = got.iter().position(|r| r.is_ok()).expect("a tracked case");
    let mut off = got.clone();
    if let Ok(q) = &mut off[ok] {
        q[5] = f64::from_bits(q[5].to_bits() ^ 1);
    }
    assert!(
        same_bits(&want, &off).is_err(),
        "one ulp in one joint is caught"
    );
    let mut swapped = got.clone();
    swapped.swap(0, 1);
    assert!(
        same_bits(&want, &swapped).is_err(),
        "lanes out of place are caught"
    );
}

#[test]
fn solving_grasps_together_gives_what_each_gives_alone() {
    // the synthetic bench scene's top grasps, some of them moved out of reach (they
    // fail at the first pose) or off the path halfway (the tracker loses them and the
    // search decides), each result and its captured flag as `solve_trajectory_with`'s
    let chain = common::panda();
    let p = IkParams::default();
    let seed = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];
    let mut all: Vec<Vec<Pose>> = postgrasp::bench::hard_trajectories(10, 5);
    all[3] = all[3]
        .iter()
        .map(|t| Pose::from_parts(nalgebra::Translation3::new(2.0, 0.0, 0.5), t.rotation))
        .collect();
    for t in &mut all[6][30..] {
        t.translation.vector.x += 0.3;
    }
    let targets: Vec<&[Pose]> = all.iter().map(|t| t.as_slice()).collect();
    let mut data = IkData::new(&chain);
    let together = ik::solve_trajectories_with(&chain, &p, &targets, &seed, &mut data, None);
    assert_eq!(together.len(), targets.len());
    for (g, t) in targets.iter().enumerate() {
        let alone = ik::solve_trajectory_with(&chain, &p, t, &seed, &mut data, None);
        assert_eq!(together[g].1, alone.1, "grasp {g}: captured flag");
        same_bits(
            std::slice::from_ref(&alone.0),
            std::slice::from_ref(&together[g].0),
        )
        .unwrap_or_else(|e| panic!("grasp {g}: {e}"));
    }
    assert!(together[3].0.as_ref().is_err_and(|f| f.step == 0));
}

#[test]
fn branches_of_grasps_together_are_each_grasps_branches_alone() {
    // `solve_branches_of` follows every grasp's branches in shared lanes (a grasp's
    // branches can span two groups); each grasp's branches must be the ones
    // `solve_branches` gives it alone: the same first poses, paths and failures, bit for
    // bit, one grasp out of reach (no branches followed) and one pushed off its path
    // halfway (branches lost there, then the search)
    let chain = common::panda();
    let p = IkParams::default();
    let seed = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];
    let mut all: Vec<Vec<Pose>> = postgrasp::bench::hard_trajectories(7, 5);
    all[2] = all[2]
        .iter()
        .map(|t| Pose::from_parts(nalgebra::Translation3::new(2.0, 0.0, 0.5), t.rotation))
        .collect();
    for t in &mut all[5][30..] {
        t.translation.vector.x += 0.3;
    }
    let targets: Vec<&[Pose]> = all.iter().map(|t| t.as_slice()).collect();
    let mut data = IkData::new(&chain);
    let together = ik::solve_branches_of(&chain, &p, &targets, &seed, 4, &mut data);
    assert_eq!(together.len(), targets.len());
    fn bits(b: &ik::Branch) -> (Vec<u64>, Result<Vec<u64>, ik::TrajectoryFailure>) {
        let words = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (
            words(&b.q0),
            b.trajectory
                .as_ref()
                .map(|q| words(q))
                .map_err(|f| f.clone()),
        )
    }
    let mut followed = 0;
    for (g, t) in targets.iter().enumerate() {
        let alone = ik::solve_branches(&chain, &p, t, &seed, 4, &mut IkData::new(&chain));
        assert_eq!(together[g].len(), alone.len(), "grasp {g}: branch count");
        for (i, (a, b)) in alone.iter().zip(&together[g]).enumerate() {
            assert_eq!(bits(a), bits(b), "grasp {g}, branch {i}");
        }
        followed += alone.len();
    }
    assert!(
        followed > 8,
        "{followed} branches: more than one group of lanes"
    );
    assert!(matches!(
        &together[2][..],
        [ik::Branch { trajectory: Err(f), .. }] if f.step == 0
    ));
    assert!(
        together[5].iter().any(|b| b.trajectory.is_err()),
        "branches lost"
    );
    // and a branch one bit off would be told apart
    let mut off = together[0][0].clone();
    off.q0[1] = f64::from_bits(off.q0[1].to_bits() ^ 1);
    assert_ne!(bits(&off), bits(&together[0][0]));
}

/// Paths made by FK of straight joint-space lines (reachable), a few pushed away from
/// the arm halfway (lost there), first poses from the start of each line.
fn joint_line_cases(chain: &Chain, n: usize, samples: usize) -> Vec<(Vec<Pose>, Vec<f64>)> {
    let mut rng = postgrasp::rng::Rng::new(17);
    (0..n)
        .map(|i| {
            let a: Vec<f64> = chain
                .dofs
                .iter()
                .map(|d| {
                    let (lo, hi) = d.range();
                    rng.uniform(0.8 * lo + 0.2 * hi, 0.2 * lo + 0.8 * hi)
                })
                .collect();
            let b: Vec<f64> = a.iter().map(|v| v + rng.uniform(-0.4, 0.4)).collect();
            let mut t: Vec<Pose> = (0..samples)
                .map(|k| {
                    let s = k as f64 / (samples - 1) as f64;
                    let q: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + s * (y - x)).collect();
                    chain.tip_pose(&q)
                })
                .collect();
            if i % 5 == 4 {
                for p in &mut t[samples / 2..] {
                    p.translation.vector.x += 5.0;
                }
            }
            (t, a)
        })
        .collect()
}

#[test]
fn lanes_track_other_chains_as_the_scalar_tracker_does() {
    // a planar 3-link arm in planar mode, and an arm with a prismatic joint and joint
    // origins that are not quarter turns (FK's general product) in position mode
    let urdf = r#"<robot name="rpr">
      <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
        <origin xyz="0 0 0.3" rpy="0.3 -0.2 0.1"/><axis xyz="0 0 1"/>
        <limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint>
      <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
        <origin xyz="0.2 0 0" rpy="0 0.4 0"/><axis xyz="1 0 0"/>
        <limit lower="0.05" upper="0.6" effort="1" velocity="1"/></joint>
      <joint name="j3" type="revolute"><parent link="l2"/><child link="tool"/>
        <origin xyz="0.1 0 0.05" rpy="0.7 0 0"/><axis xyz="0 1 0"/>
        <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
    </robot>"#;
    let rpr = Chain::from_urdf_str(urdf, "inline.urdf", "base", "tool").expect("rpr loads");
    let planar = IkParams {
        mode: IkMode::Planar,
        ..IkParams::default()
    };
    let position = IkParams {
        mode: IkMode::Position,
        ..IkParams::default()
    };
    for (chain, p) in [(common::planar3(), planar), (rpr, position)] {
        let cases = joint_line_cases(&chain, 20, 40);
        let want = scalar(&chain, &p, &cases);
        let lost = want.iter().filter(|r| r.is_err()).count();
        assert!(
            lost >= 2 && lost + 8 <= want.len(),
            "{lost} of {} lost",
            want.len()
        );
        each_isa(|isa| {
            let got = through_lanes(&chain, &p, &cases, isa);
            same_bits(&want, &got).unwrap_or_else(|e| panic!("{} {isa:?}: {e}", chain.origin));
        });
    }
}
