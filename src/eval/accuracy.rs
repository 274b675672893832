//! Micro-triangle accuracy of an encoding against the exact 4-state bake at the same levels.
//!
//! Per micro-triangle, with `t` the exact state (truth) and `e` the evaluated one:
//!
//! | `t` | `e` | counted as |
//! | --- | --- | --- |
//! | known | the same | right |
//! | known | the other known state | **error** (a 2-state, sampled or majority state that contradicts the alpha test everywhere on it) |
//! | known | unknown | *made unknown*: not an error (the any-hit fallback decides), but GPU work |
//! | unknown | known | *forced*: decided without the alpha test although the test differs across it; not counted as an error here (it is right on part of it), the pixel error shows it |
//! | unknown | unknown | right |
//!
//! Fractions are over every micro-triangle of every masked triangle (special indices count
//! their `4^level` micro-triangles). Cost: O(4^L) per distinct (truth map, evaluated map) pair,
//! not per triangle: triangles that share both maps are counted once and weighted.

use std::collections::HashMap;

use crate::micromap::micromaps::{Micromaps, OmmIndex};
use crate::micromap::state::OpacityState;

use super::EvalError;

/// Counts of one comparison, in micro-triangles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Accuracy {
    /// Micro-triangles compared.
    pub total: u64,
    /// Known in both, different.
    pub errors: u64,
    /// Known in the truth, unknown in the evaluated encoding.
    pub made_unknown: u64,
    /// Unknown in the truth, known in the evaluated encoding.
    pub forced: u64,
}

impl Accuracy {
    fn frac(&self, x: u64) -> f64 {
        if self.total == 0 {
            0.0
        } else {
            x as f64 / self.total as f64
        }
    }
    /// `errors / total`.
    pub fn error_fraction(&self) -> f64 {
        self.frac(self.errors)
    }
    /// `made_unknown / total`.
    pub fn made_unknown_fraction(&self) -> f64 {
        self.frac(self.made_unknown)
    }
    /// `forced / total`.
    pub fn forced_fraction(&self) -> f64 {
        self.frac(self.forced)
    }
}

fn state_of(m: &Micromaps, index: OmmIndex, micro: u32) -> Option<OpacityState> {
    match index {
        OmmIndex::Special(s) => Some(s.0),
        OmmIndex::Map(k) => m.maps.get(k as usize)?.get(micro),
    }
}

/// Compares `eval` with `truth`: both bakes of the same scene with the same level choice, so
/// their entries name the same triangles at the same levels (checked; a mismatch is an error).
pub fn compare(truth: &Micromaps, eval: &Micromaps) -> Result<Accuracy, EvalError> {
    if truth.entries.len() != eval.entries.len() {
        return Err(EvalError::Mismatch(format!(
            "{} truth entries, {} evaluated",
            truth.entries.len(),
            eval.entries.len()
        )));
    }
    // Distinct (truth index, evaluated index, level) → number of triangles.
    let mut pairs: HashMap<(i32, i32, u32), (OmmIndex, OmmIndex, u64)> = HashMap::new();
    for (t, e) in truth.entries.iter().zip(&eval.entries) {
        if t.triangle != e.triangle || t.level != e.level {
            return Err(EvalError::Mismatch(format!(
                "truth entry for triangle {} at level {} against triangle {} at level {}",
                t.triangle,
                t.level.get(),
                e.triangle,
                e.level.get()
            )));
        }
        pairs
            .entry((t.index.value(), e.index.value(), t.level.get()))
            .or_insert((t.index, e.index, 0))
            .2 += 1;
    }
    let mut acc = Accuracy::default();
    for (&(_, _, level), &(ti, ei, weight)) in &pairs {
        let count = 1u32 << (2 * level);
        let mut one = Accuracy::default();
        for micro in 0..count {
            let (Some(t), Some(e)) = (state_of(truth, ti, micro), state_of(eval, ei, micro)) else {
                return Err(EvalError::Mismatch(format!(
                    "a level-{level} map ends before micro-triangle {micro}"
                )));
            };
            match (t.is_known(), e.is_known()) {
                (true, true) if t != e => one.errors += 1,
                (true, false) => one.made_unknown += 1,
                (false, true) => one.forced += 1,
                _ => {}
            }
        }
        acc.total += count as u64 * weight;
        acc.errors += one.errors * weight;
        acc.made_unknown += one.made_unknown * weight;
        acc.forced += one.forced * weight;
    }
    Ok(acc)
}

/// Fraction of pixels of `image` that differ from `reference` (both packed RGBA8, same size).
pub fn pixel_error(image: &[u32], reference: &[u32]) -> f64 {
    if reference.is_empty() || image.len() != reference.len() {
        return 1.0;
    }
    let differ = image.iter().zip(reference).filter(|(a, b)| a != b).count();
    differ as f64 / reference.len() as f64
}
