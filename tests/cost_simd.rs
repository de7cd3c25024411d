//! The f32 SIMD CPU backend against the f64 reference, on every instruction set this
//! CPU has (AVX-512 intrinsics, portable code built for AVX2, plain portable code),
//! with the same seeded cases and the same rule as the GPU.

mod common;

use common::equivalence;
use postgrasp::cost::simd::{Isa, SimdBackend};

fn each_isa(f: fn(&mut dyn postgrasp::cost::CostBackend)) {
    let mut ran = 0;
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() {
            eprintln!("note: this CPU lacks {isa:?}; not tested here");
            continue;
        }
        let mut b = SimdBackend::with_isa(isa);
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
fn allowed_contact_masks_match_the_reference() {
    each_isa(equivalence::allowed_contact_masks);
}

/// Small frames' sphere centres kept for re-scoring (`prepare_rescoring`, as a live
/// session asks) give the bits the scores computing them from the poses give, on
/// every instruction set, with allowed contacts and rows whose leftover steps share
/// lane groups; and both meet the reference. A kept copy from another batch is told
/// apart.
#[test]
fn kept_sphere_centres_score_as_centres_from_the_poses() {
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
    let (mut ran, mut with_small) = (0, 0);
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() {
            continue;
        }
        let mut rng = Rng::new(808);
        for case in 0..6 {
            let rows = 3 + case * 5;
            let steps = 7 + case * 29;
            let points = [2, 3, 4, 9, 14, 4][case];
            let (batch, obs) =
                equivalence::random_case(&mut rng, rows, steps, points, 1 + case % 3);
            with_small += (batch.table.direct_spheres() > 0) as usize;
            let near = equivalence::near_plane(&batch, &obs);
            let mut packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
            if case % 2 == 1 {
                let mut skip = vec![false; points];
                skip[0] = true;
                skip[points - 1] = true;
                packed = packed.with_skips(&[Some(skip)]);
            }
            let batch = Arc::new(batch);
            let params = postgrasp::cost::CostParams::default();
            let mut b = SimdBackend::with_isa(isa);
            b.load(batch.clone()).unwrap();
            let from_poses = b.score(&packed, &params).unwrap();
            b.prepare_rescoring().unwrap();
            let kept = b.score(&packed, &params).unwrap();
            assert_eq!(bits(&kept), bits(&from_poses), "{isa:?} case {case}");
            let reference = postgrasp::cost::cpu::CpuBackend::new()
                .evaluate(batch.clone(), &packed, &params)
                .unwrap();
            equivalence::compare(&reference, &kept, &near)
                .unwrap_or_else(|e| panic!("{isa:?} case {case}: {e}"));
            // centres kept from other poses are wrong here: rows moved by 5 cm in x do
            // not pass for these
            if case == 0 {
                let mut moved = (*batch).clone();
                for p in moved.poses.iter_mut() {
                    p.rows[0][3] += 0.05;
                }
                let mut other = SimdBackend::with_isa(isa);
                other.load(Arc::new(moved)).unwrap();
                other.prepare_rescoring().unwrap();
                let shifted = other.score(&packed, &params).unwrap();
                assert!(equivalence::compare(&reference, &shifted, &near).is_err());
            }
        }
        ran += 1;
    }
    assert!(ran >= 1);
    assert!(with_small >= 4 * ran, "most cases have small frames");
}
