//! The f32 SIMD CPU backend against the f64 reference, on every instruction set this
//! CPU has (AVX-512 intrinsics, portable code built for AVX2, plain portable code),
//! with the same seeded cases and the same rule as the GPU.

mod common;

use common::equivalence;
use postgrasp::cost::cpu::{CpuBackend, Isa};

fn each_isa(f: fn(&mut dyn postgrasp::cost::CostBackend)) {
    let mut ran = 0;
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() {
            eprintln!("note: this CPU lacks {isa:?}; not tested here");
            continue;
        }
        let mut b = CpuBackend::with_isa(isa);
        assert_eq!(b.isa(), isa);
        f(&mut b);
        ran += 1;
    }
    assert!(ran >= 1);
}

#[test]
fn seeded_random_batches_match_the_reference() {
    each_isa(equivalence::seeded_random_batches);
}

#[test]
fn a_deliberately_wrong_result_is_caught() {
    each_isa(equivalence::a_deliberately_wrong_result_is_caught);
}

#[test]
fn edge_cases() {
    each_isa(equivalence::edge_cases);
}

#[test]
fn resident_batch_rescored_with_moving_obstacles() {
    each_isa(equivalence::resident_batch_rescored);
}

#[test]
fn slabs_mixed_with_single_planes_match_the_reference() {
    each_isa(equivalence::slabs_mixed_with_single_planes);
}

#[test]
fn allowed_contact_masks_match_the_reference() {
    each_isa(equivalence::allowed_contact_masks);
}

/// Small frames' sphere centres and larger frames' poses kept for re-scoring
/// (`prepare_rescoring`, as a live session asks) give the bits the scores reading the
/// poses give, on every instruction set, with allowed contacts and rows whose leftover
/// steps share lane groups; and both meet the reference. A kept copy from another
/// batch is told apart, whether only its small frames or only its larger frames moved.
#[test]
fn kept_centres_and_poses_score_as_the_poses() {
    use postgrasp::batch::PackedObstacles;
    use postgrasp::cost::CostBackend;
    use postgrasp::rng::Rng;
    use std::sync::Arc;
    let bits = |v: &[postgrasp::cost::RowCost]| {
        v.iter()
            .map(|r| {
                (
                    r.cost.to_bits(),
                    r.colliding_samples,
                    r.min_clearance.to_bits(),
                    r.first_collision.map(|c| (c.step, c.point, c.obstacle)),
                )
            })
            .collect::<Vec<_>>()
    };
    let (mut ran, mut with_small, mut with_large) = (0, 0, 0);
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() {
            continue;
        }
        let mut rng = Rng::new(808);
        for case in 0..8 {
            let rows = 3 + case * 5;
            let steps = 7 + case * 29;
            let points = [2, 3, 4, 9, 14, 4, 90, 78][case];
            let (batch, obs) =
                equivalence::random_case(&mut rng, rows, steps, points, 1 + case % 3);
            with_small += (batch.table.direct_spheres() > 0) as usize;
            // frames of more spheres than a direct frame: their poses are kept
            let large: Vec<bool> = batch
                .table
                .frames
                .iter()
                .map(|f| f.count > postgrasp::batch::DIRECT_SPHERES)
                .collect();
            with_large += large.contains(&true) as usize;
            let near = equivalence::near_plane(&batch, &obs);
            let mut packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
            if case % 2 == 1 {
                let mut skip = vec![false; points];
                skip[0] = true;
                skip[points - 1] = true;
                packed = packed.with_skips(&[Some(&skip[..])]);
            }
            let batch = Arc::new(batch);
            let params = postgrasp::cost::CostParams::default();
            let mut b = CpuBackend::with_isa(isa);
            b.load(batch.clone()).unwrap();
            let from_poses = b.score(&packed, &params).unwrap();
            b.prepare_rescoring().unwrap();
            let kept = b.score(&packed, &params).unwrap();
            assert_eq!(bits(&kept), bits(&from_poses), "{isa:?} case {case}");
            let reference = postgrasp::cost::reference::ReferenceBackend::new()
                .evaluate(batch.clone(), &packed, &params)
                .unwrap();
            equivalence::compare(&reference, &kept, &near)
                .unwrap_or_else(|e| panic!("{isa:?} case {case}: {e}"));
            // values kept from other poses are wrong here: the small frames' poses, or
            // the large frames', moved by 5 cm in x do not pass for these
            for moved_large in [false, true] {
                let frames = batch.frames();
                let moved_any =
                    (0..frames).any(|f| large[f] == moved_large && batch.table.frames[f].count > 0);
                if !moved_any {
                    continue;
                }
                let mut moved = (*batch).clone();
                for (i, p) in moved.poses.iter_mut().enumerate() {
                    let f = i % frames;
                    if large[f] == moved_large && batch.table.frames[f].count > 0 {
                        p.rows[0][3] += 0.05;
                    }
                }
                let mut other = CpuBackend::with_isa(isa);
                other.load(Arc::new(moved)).unwrap();
                other.prepare_rescoring().unwrap();
                let shifted = other.score(&packed, &params).unwrap();
                assert!(
                    equivalence::compare(&reference, &shifted, &near).is_err(),
                    "{isa:?} case {case}: kept values of moved {} frames passed",
                    if moved_large { "large" } else { "small" }
                );
            }
        }
        ran += 1;
    }
    assert!(ran >= 1);
    assert!(with_small >= 4 * ran, "most cases have small frames");
    assert!(with_large >= 2 * ran, "some cases have large frames");
}

/// Convex obstacles that are not boxes, against frames of at most four spheres (which
/// take a box's opposite faces as slabs and other planes one by one): a box cut by an
/// oblique plane (three slabs and one plane), a half-space (one plane), a tetrahedron
/// (four), on every instruction set, with and without allowed contacts, kept centres
/// and centres from the poses alike; all meet the reference, and the same obstacles
/// with one plane moved by 1 mm are told apart.
#[test]
fn small_frames_against_slabs_and_single_planes_match_the_reference() {
    use postgrasp::batch::PackedObstacles;
    use postgrasp::cost::CostBackend;
    use postgrasp::rng::Rng;
    use std::sync::Arc;
    let mut rng = Rng::new(4242);
    let mut ran = 0;
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() {
            continue;
        }
        for case in 0..4 {
            let (rows, steps, points) = (5 + case, 37 + 13 * case, [3, 4, 2, 4][case]);
            let (batch, boxes) = equivalence::random_case(&mut rng, rows, steps, points, 1);
            assert!(batch.table.direct_spheres() > 0);
            let mut cut = boxes[0].clone();
            let n = nalgebra::Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            )
            .normalize();
            // through the box, near its middle: every plane of the box still counts
            let mid = nalgebra::Vector3::new(
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
                rng.uniform(0.4, 0.6),
            );
            cut.push([n.x, n.y, n.z, n.dot(&mid) + 0.05]);
            let table = vec![[0.0, 0.0, 1.0, rng.uniform(0.1, 0.3)]];
            let corners = [
                [-0.3, -0.2, 0.2],
                [0.3, -0.2, 0.2],
                [0.0, 0.35, 0.25],
                [0.0, 0.0, 0.8],
            ];
            let tetra: Vec<[f64; 4]> = (0..4)
                .map(|skip| {
                    let p: Vec<nalgebra::Vector3<f64>> = (0..4)
                        .filter(|&i| i != skip)
                        .map(|i| nalgebra::Vector3::from(corners[i]))
                        .collect();
                    let mut n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
                    let away = nalgebra::Vector3::from(corners[skip]);
                    if n.dot(&(away - p[0])) > 0.0 {
                        n = -n;
                    }
                    [n.x, n.y, n.z, n.dot(&p[0])]
                })
                .collect();
            let obs = vec![cut, table, tetra];
            let near = equivalence::near_plane(&batch, &obs);
            let mut packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
            if case % 2 == 1 {
                let mut skip = vec![false; points];
                skip[1] = true;
                packed = packed.with_skips(&[Some(&skip[..]), None, None]);
            }
            let batch = Arc::new(batch);
            let params = postgrasp::cost::CostParams::default();
            let reference = postgrasp::cost::reference::ReferenceBackend::new()
                .evaluate(batch.clone(), &packed, &params)
                .unwrap();
            let mut b = CpuBackend::with_isa(isa);
            b.load(batch.clone()).unwrap();
            let from_poses = b.score(&packed, &params).unwrap();
            equivalence::compare(&reference, &from_poses, &near)
                .unwrap_or_else(|e| panic!("{isa:?} case {case}, from the poses: {e}"));
            b.prepare_rescoring().unwrap();
            let kept = b.score(&packed, &params).unwrap();
            equivalence::compare(&reference, &kept, &near)
                .unwrap_or_else(|e| panic!("{isa:?} case {case}, kept: {e}"));
            // one plane of each obstacle moved by 1 mm: told apart from the reference
            for i in 0..obs.len() {
                let mut moved = obs.clone();
                moved[i][0][3] += 1e-3;
                let packed = PackedObstacles::new(moved.iter().map(|o| o.as_slice()));
                let wrong = b.score(&packed, &params).unwrap();
                assert!(
                    equivalence::compare(&reference, &wrong, &near).is_err(),
                    "{isa:?} case {case}: obstacle {i} moved by 1 mm passed"
                );
            }
        }
        ran += 1;
    }
    assert!(ran >= 1);
}

/// Opposite planes pair into slabs only where they bound something (`o1 + o2 >= 0`);
/// the rest stay single planes.
#[test]
fn opposite_planes_pair_into_slabs_only_when_they_bound_something() {
    use postgrasp::cost::cpu::DirectPlanes;
    let boxed = [
        [1.0, 0.0, 0.0, 0.5],
        [0.0, 1.0, 0.0, 0.2],
        [-1.0, 0.0, 0.0, -0.1],
        [0.0, -1.0, 0.0, 0.3],
        [0.0, 0.0, 1.0, 0.9],
    ];
    let d = DirectPlanes::new(&boxed, &[0.05, 0.0], None);
    assert_eq!((d.slabs.len(), d.singles.len()), (2, 1));
    // x in [0.1, 0.5]: m = 0.3, w = 0.2; y in [-0.3, 0.2]: m = -0.05, w = 0.25
    let close = |a: [f32; 4], b: [f32; 4]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-7);
    assert!(close(d.slabs[0], [1.0, 0.0, 0.0, -0.3]), "{:?}", d.slabs[0]);
    assert!(close(d.slabs[1], [0.0, 1.0, 0.0, 0.05]), "{:?}", d.slabs[1]);
    assert_eq!(d.off.len(), 2 * 3);
    // per sphere: the slabs' w + r, then the single plane's -(o + r)
    assert!((d.off[0] - 0.25).abs() < 1e-7 && (d.off[2] + 0.95).abs() < 1e-7);
    assert_eq!(d.live, 2);
    // x <= 0.1 and x >= 0.2 bound nothing: two single planes
    let empty = [[1.0, 0.0, 0.0, 0.1], [-1.0, 0.0, 0.0, -0.2]];
    let d = DirectPlanes::new(&empty, &[0.01], Some(vec![true]));
    assert_eq!((d.slabs.len(), d.singles.len(), d.live), (0, 2, 0));
}

/// A frame posed alike at every step of every row (a fixed base) is scored once per
/// score, on every instruction set: the costs meet the reference, the scorer names
/// that frame, and the backend's bits equal the scorer's. Where one row moves that
/// frame at one step, its task scores every frame and still meets the reference;
/// the unmoved batch's costs are told apart from the moved batch's reference (what
/// stale fixed terms would give).
#[test]
fn fixed_frames_scored_once_match_the_reference() {
    use postgrasp::batch::PackedObstacles;
    use postgrasp::cost::CostParams;
    use postgrasp::cost::cpu::RowScorer;
    // 100 spheres over 2 to 6 frames: clustered frames, the kind scored once
    let mut rng = postgrasp::rng::Rng::new(5);
    let (mut batch, obs) = loop {
        let c = equivalence::random_case(&mut rng, 9, 7, 100, 3);
        if c.0.table.frames.len() >= 2 {
            break c;
        }
    };
    let packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
    let nf = batch.table.frames.len();
    let base = batch.poses[0];
    for rk in 0..batch.rows * batch.steps {
        batch.poses[rk * nf] = base;
    }
    let params = CostParams::default();
    let mut moved = batch.clone();
    let (r, k) = (5, 3);
    moved.poses[(r * moved.steps + k) * nf] = moved.poses[(r * moved.steps + k) * nf + 1];
    for isa in Isa::all().into_iter().filter(|i| i.available()) {
        let mut b = CpuBackend::with_isa(isa);
        let (reference, got, near) = equivalence::both(&mut b, batch.clone(), &obs, params);
        equivalence::compare(&reference, &got, &near).unwrap_or_else(|e| panic!("{isa:?}: {e}"));
        let scorer = RowScorer::new(isa, &packed, &batch, &params).unwrap();
        let rows = scorer.rows(&batch.poses, batch.rows);
        assert_eq!(scorer.fixed_frames(), vec![0], "{isa:?}");
        for (a, g) in rows.iter().zip(&got) {
            assert_eq!(a.cost.to_bits(), g.cost.to_bits(), "{isa:?}");
        }
        let (moved_ref, moved_got, moved_near) =
            equivalence::both(&mut b, moved.clone(), &obs, params);
        equivalence::compare(&moved_ref, &moved_got, &moved_near)
            .unwrap_or_else(|e| panic!("{isa:?}, moved: {e}"));
        assert!(
            equivalence::compare(&moved_ref, &got, &moved_near).is_err(),
            "{isa:?}: the unmoved costs pass for the moved batch's"
        );
    }
}
