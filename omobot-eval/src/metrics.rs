//! Binary classification metrics (fall = positive): confusion matrix, accuracy, precision, recall, F1.
//!
//! A ratio whose denominator is zero is reported as 0 (for example the precision of a classifier
//! that never says "fall"), so every metric is a number in [0, 1].

use serde::{Deserialize, Serialize};

/// Counts of a binary classifier's outcomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Confusion {
    /// Fall, said fall.
    pub tp: usize,
    /// Not fall, said fall.
    pub fp: usize,
    /// Not fall, said not fall.
    pub tn: usize,
    /// Fall, said not fall.
    #[serde(rename = "fn")]
    pub fn_: usize,
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

impl Confusion {
    /// Adds one outcome.
    pub fn add(&mut self, truth: bool, predicted: bool) {
        match (truth, predicted) {
            (true, true) => self.tp += 1,
            (false, true) => self.fp += 1,
            (false, false) => self.tn += 1,
            (true, false) => self.fn_ += 1,
        }
    }

    /// Number of outcomes.
    pub fn total(&self) -> usize {
        self.tp + self.fp + self.tn + self.fn_
    }

    /// The derived metrics.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_eval::Confusion;
    /// let m = Confusion { tp: 6, fp: 2, tn: 10, fn_: 2 }.metrics();
    /// assert_relative_eq!(m.accuracy, 0.8);
    /// assert_relative_eq!(m.precision, 0.75);
    /// assert_relative_eq!(m.recall, 0.75);
    /// assert_relative_eq!(m.f1, 0.75);
    /// ```
    pub fn metrics(&self) -> Metrics {
        let precision = ratio(self.tp, self.tp + self.fp);
        let recall = ratio(self.tp, self.tp + self.fn_);
        let f1 = if precision + recall > 0.0 { 2.0 * precision * recall / (precision + recall) } else { 0.0 };
        Metrics { n: self.total(), accuracy: ratio(self.tp + self.tn, self.total()), precision, recall, f1, confusion: *self }
    }
}

/// The metrics of one classifier on one set of images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Images scored.
    pub n: usize,
    /// (TP + TN) / n.
    pub accuracy: f64,
    /// TP / (TP + FP).
    pub precision: f64,
    /// TP / (TP + FN).
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
    /// The counts.
    pub confusion: Confusion,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_and_one_sided_cases_are_zero_not_nan() {
        let m = Confusion::default().metrics();
        assert_eq!((m.accuracy, m.precision, m.recall, m.f1), (0.0, 0.0, 0.0, 0.0));
        let mut c = Confusion::default();
        c.add(false, false);
        c.add(true, false);
        let m = c.metrics();
        assert_eq!(m.accuracy, 0.5);
        assert_eq!(m.precision, 0.0);
        assert_eq!(m.f1, 0.0);
    }
}
