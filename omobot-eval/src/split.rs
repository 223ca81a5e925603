//! Leak-free train / validation / test splits by group (recording sequence), seeded and
//! independent of the order the samples were listed in.
//!
//! The distinct group keys are sorted, shuffled with a seeded ChaCha8 generator, and dealt out in
//! that order: to the test part until it holds at least `test_fraction` of the images, then to
//! validation until it holds `val_fraction`, the rest to training. A group is never on two sides.

use std::collections::{BTreeMap, HashMap};

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dataset::Sample;

/// One side of a split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    /// Fitting data.
    Train,
    /// Early-stopping / model-selection data.
    Val,
    /// Held-out evaluation data.
    Test,
}

impl Part {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Train => "train",
            Self::Val => "val",
            Self::Test => "test",
        }
    }
}

/// A seeded split by group.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroupSplit {
    /// Seed of the shuffle.
    pub seed: u64,
    /// Share of images held out for testing.
    pub test_fraction: f64,
    /// Share of images for validation.
    pub val_fraction: f64,
}

impl Default for GroupSplit {
    fn default() -> Self {
        Self { seed: 42, test_fraction: 0.3, val_fraction: 0.2 }
    }
}

impl GroupSplit {
    /// The part of every sample, in the samples' order.
    ///
    /// ```
    /// use omobot_eval::{GroupSplit, Part, Sample};
    /// let s = |name: &str, group: &str| Sample { path: name.into(), name: name.into(), fallen: false, group: Some(group.into()), boxes: None };
    /// let samples = vec![s("a1", "a"), s("a2", "a"), s("b1", "b"), s("c1", "c")];
    /// let parts = GroupSplit { seed: 1, test_fraction: 0.25, val_fraction: 0.0 }.assign(&samples);
    /// assert_eq!(parts[0], parts[1]); // same group, same side
    /// assert!(parts.contains(&Part::Test) && parts.contains(&Part::Train));
    /// ```
    pub fn assign(&self, samples: &[Sample]) -> Vec<Part> {
        let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
        for s in samples {
            *counts.entry(s.group_key()).or_default() += 1;
        }
        let mut groups: Vec<&str> = counts.keys().copied().collect();
        groups.shuffle(&mut ChaCha8Rng::seed_from_u64(self.seed));
        let n = samples.len() as f64;
        let (test_target, val_target) = (self.test_fraction.clamp(0.0, 1.0) * n, self.val_fraction.clamp(0.0, 1.0) * n);
        let (mut test_n, mut val_n) = (0usize, 0usize);
        let mut part_of: HashMap<&str, Part> = HashMap::new();
        for g in groups {
            let c = counts[g];
            let part = if (test_n as f64) < test_target {
                test_n += c;
                Part::Test
            } else if (val_n as f64) < val_target {
                val_n += c;
                Part::Val
            } else {
                Part::Train
            };
            part_of.insert(g, part);
        }
        samples.iter().map(|s| part_of.get(s.group_key()).copied().unwrap_or(Part::Train)).collect()
    }

    /// The parts of `other`'s samples (a re-rendered copy of `main`, say) taken from their group's
    /// part in `main`'s split, so that no group is on two sides; `None` for a group `main` lacks.
    ///
    /// ```
    /// use omobot_eval::{GroupSplit, Sample};
    /// let s = |name: &str, group: &str| Sample { path: name.into(), name: name.into(), fallen: false, group: Some(group.into()), boxes: None };
    /// let main = vec![s("a1", "a"), s("b1", "b"), s("c1", "c"), s("d1", "d")];
    /// let split = GroupSplit { seed: 3, test_fraction: 0.5, val_fraction: 0.0 };
    /// let copy = vec![s("b1-low", "b"), s("z1", "z")];
    /// let parts = split.assign_like(&main, &copy);
    /// assert_eq!(parts[0], Some(split.assign(&main)[1]));
    /// assert_eq!(parts[1], None);
    /// ```
    pub fn assign_like(&self, main: &[Sample], other: &[Sample]) -> Vec<Option<Part>> {
        let parts = self.assign(main);
        let by_group: HashMap<&str, Part> = main.iter().zip(&parts).map(|(s, p)| (s.group_key(), *p)).collect();
        other.iter().map(|s| by_group.get(s.group_key()).copied()).collect()
    }
}

/// Which images to use, as a plain choice (for command lines); [`Selection::new`] adds the split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Subset {
    /// Every image.
    #[default]
    All,
    /// The training groups of the group split.
    Train,
    /// The validation groups.
    Val,
    /// The held-out test groups (what the MLP training never sees).
    Test,
}

/// Which samples an evaluation uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Selection {
    /// Every sample.
    All,
    /// One part of a group split.
    Part {
        /// The split.
        split: GroupSplit,
        /// The part kept.
        part: Part,
    },
}

impl Selection {
    /// The selection of `subset` under `split`.
    pub fn new(subset: Subset, split: GroupSplit) -> Self {
        let part = match subset {
            Subset::All => return Self::All,
            Subset::Train => Part::Train,
            Subset::Val => Part::Val,
            Subset::Test => Part::Test,
        };
        Self::Part { split, part }
    }

    /// The selection in words, for reports.
    ///
    /// ```
    /// use omobot_eval::{GroupSplit, Part, Selection};
    /// assert_eq!(Selection::All.describe(), "all images");
    /// let s = Selection::Part { split: GroupSplit::default(), part: Part::Test };
    /// assert_eq!(s.describe(), "test part of the group split (seed 42, test 30 %, validation 20 %)");
    /// ```
    pub fn describe(&self) -> String {
        match self {
            Self::All => "all images".into(),
            Self::Part { split, part } => format!(
                "{} part of the group split (seed {}, test {:.0} %, validation {:.0} %)",
                part.name(),
                split.seed,
                100.0 * split.test_fraction,
                100.0 * split.val_fraction
            ),
        }
    }

    /// Indices of the selected samples.
    pub fn indices(&self, samples: &[Sample]) -> Vec<usize> {
        match self {
            Self::All => (0..samples.len()).collect(),
            Self::Part { split, part } => split.assign(samples).iter().enumerate().filter(|(_, p)| *p == part).map(|(i, _)| i).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample(i: usize, g: usize) -> Sample {
        Sample {
            path: format!("{i}").into(),
            name: format!("img{i}"),
            fallen: i.is_multiple_of(2),
            group: Some(format!("g{g}")),
            boxes: None,
        }
    }

    proptest! {
        #[test]
        fn groups_never_straddle_and_order_does_not_matter(groups in proptest::collection::vec(0usize..30, 1..120), seed in 0u64..1000) {
            let samples: Vec<Sample> = groups.iter().enumerate().map(|(i, g)| sample(i, *g)).collect();
            let split = GroupSplit { seed, ..Default::default() };
            let parts = split.assign(&samples);
            let mut seen: HashMap<String, Part> = HashMap::new();
            for (s, p) in samples.iter().zip(&parts) {
                let prev = seen.insert(s.group_key().to_string(), *p);
                prop_assert!(prev.is_none_or(|q| q == *p));
            }
            let mut reversed = samples.clone();
            reversed.reverse();
            let parts_rev = split.assign(&reversed);
            for (s, p) in reversed.iter().zip(&parts_rev) {
                prop_assert_eq!(seen[s.group_key()], *p);
            }
        }
    }

    #[test]
    fn fractions_are_roughly_met_with_many_groups() {
        let samples: Vec<Sample> = (0..1000).map(|i| sample(i, i)).collect();
        let parts = GroupSplit::default().assign(&samples);
        let test = parts.iter().filter(|p| **p == Part::Test).count();
        let val = parts.iter().filter(|p| **p == Part::Val).count();
        assert_eq!(test, 300);
        assert_eq!(val, 200);
    }
}
