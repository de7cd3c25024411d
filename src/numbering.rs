//! One numbering for people and programs: grasps are numbered from 1 in every output
//! (the table, the `best:` line, JSON `index`/`best`/`ranking`, CSV, live lines), as
//! the default names `g1, g2, ...` and the paper's figures are. In Rust the same values
//! are 0-based positions (`report.grasps[i]`); these serde adapters convert at the edge.
//! In JSON, grasp `n` is `grasps[n - 1]`.

use serde::{Deserialize, Deserializer, Serializer};

/// The number people see for the 0-based position `i`.
pub fn number(i: usize) -> usize {
    i + 1
}

fn back<E: serde::de::Error>(n: usize) -> Result<usize, E> {
    n.checked_sub(1)
        .ok_or_else(|| E::custom("grasp numbers start at 1"))
}

pub mod one {
    use super::*;
    pub fn serialize<S: Serializer>(i: &usize, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(number(*i) as u64)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
        back(usize::deserialize(d)?)
    }
}

pub mod option {
    use super::*;
    pub fn serialize<S: Serializer>(i: &Option<usize>, s: S) -> Result<S::Ok, S::Error> {
        match i {
            Some(i) => s.serialize_some(&number(*i)),
            None => s.serialize_none(),
        }
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
        Option::<usize>::deserialize(d)?.map(back).transpose()
    }
}

pub mod list {
    use super::*;
    use serde::ser::SerializeSeq;
    pub fn serialize<S: Serializer>(v: &[usize], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(v.len()))?;
        for i in v {
            seq.serialize_element(&number(*i))?;
        }
        seq.end()
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<usize>, D::Error> {
        Vec::<usize>::deserialize(d)?
            .into_iter()
            .map(back)
            .collect()
    }
}
