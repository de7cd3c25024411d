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
