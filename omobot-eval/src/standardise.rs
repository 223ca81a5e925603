//! Feature standardisation for the trainers (the fall MLP and the view scorer): the training
//! set's per-feature mean and population standard deviation, fitted once and applied to every set
//! (training, validation); a model keeps them, rounded to `f32`, as its `feature_mean` and
//! `feature_std`.

use std::ops::{Div, Sub};

/// Standard deviations at most this are taken as 1: a feature that does not vary is centred, not
/// blown up.
pub const MIN_FEATURE_STD: f64 = 1e-6;

/// The per-feature mean and standard deviation of a training set, in the precision `T` its
/// trainer computes in: `f64` for the fall MLP ([`Standardiser::fit`]), `f32` for the view scorer
/// ([`Standardiser::fit_f32`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Standardiser<T = f64> {
    mean: Vec<T>,
    std: Vec<T>,
}

impl<T: Copy + From<f32> + Sub<Output = T> + Div<Output = T>> Standardiser<T> {
    /// Number of features.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// No features.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// Per-feature means.
    pub fn mean(&self) -> &[T] {
        &self.mean
    }

    /// Per-feature standard deviations (each above [`MIN_FEATURE_STD`], or 1).
    pub fn std(&self) -> &[T] {
        &self.std
    }

    /// Feature `index` of value `value`, standardised: `(value − mean) / std`, in `T`.
    pub fn value(&self, index: usize, value: f32) -> T {
        (T::from(value) - self.mean[index]) / self.std[index]
    }

    /// A row's first [`Standardiser::len`] values, standardised.
    pub fn standardise(&self, row: &[f32]) -> Vec<T> {
        row.iter().take(self.len()).enumerate().map(|(i, v)| self.value(i, *v)).collect()
    }
}

/// `rows` as an iterator that can be walked again, `None` without rows or when a row has fewer
/// than `features` values.
fn checked<'a, I>(rows: I, features: usize) -> Option<(I::IntoIter, usize)>
where
    I: IntoIterator<Item = &'a [f32]>,
    I::IntoIter: Clone,
{
    let rows = rows.into_iter();
    let count = rows.clone().count();
    (count > 0 && rows.clone().all(|r| r.len() >= features)).then_some((rows, count))
}

impl Standardiser<f64> {
    /// Fits the first `features` values of every row in `f64` (mean = Σv / n, variance =
    /// Σ(v − mean)² / n); `None` without rows or when a row is shorter.
    ///
    /// ```
    /// use omobot_eval::Standardiser;
    /// let rows = [[1.0f32, 5.0], [3.0, 5.0]];
    /// let s = Standardiser::fit(rows.iter().map(|r| r.as_slice()), 2).unwrap();
    /// assert_eq!((s.mean(), s.std()), (&[2.0, 5.0][..], &[1.0, 1.0][..])); // 5 never varies: deviation 1
    /// assert_eq!(s.standardise(&[3.0, 6.0]), vec![1.0, 1.0]);
    /// assert!(Standardiser::fit(std::iter::empty::<&[f32]>(), 2).is_none());
    /// ```
    pub fn fit<'a, I>(rows: I, features: usize) -> Option<Self>
    where
        I: IntoIterator<Item = &'a [f32]>,
        I::IntoIter: Clone,
    {
        let (rows, count) = checked(rows, features)?;
        let n = count as f64;
        let mean: Vec<f64> = (0..features).map(|c| rows.clone().map(|r| f64::from(r[c])).sum::<f64>() / n).collect();
        let std = (0..features)
            .map(|c| {
                let var = rows.clone().map(|r| (f64::from(r[c]) - mean[c]).powi(2)).sum::<f64>() / n;
                if var.sqrt() > MIN_FEATURE_STD { var.sqrt() } else { 1.0 }
            })
            .collect();
        Some(Self { mean, std })
    }

    /// The means as a model file keeps them.
    pub fn mean_f32(&self) -> Vec<f32> {
        self.mean.iter().map(|&v| v as f32).collect()
    }

    /// The standard deviations as a model file keeps them.
    pub fn std_f32(&self) -> Vec<f32> {
        self.std.iter().map(|&v| v as f32).collect()
    }
}

impl Standardiser<f32> {
    /// Fits the first `features` values of every row in `f32`, summing v / n and (v − mean)² / n
    /// row by row: the view scorer's statistics, as `models/view-scorer.json` was fitted (the
    /// `f64` [`Standardiser::fit`] would move that file's values by up to 1e-5). `None` without
    /// rows or when a row is shorter.
    ///
    /// ```
    /// use omobot_eval::Standardiser;
    /// let rows = [[1.0f32, 5.0], [3.0, 5.0]];
    /// let s = Standardiser::fit_f32(rows.iter().map(|r| r.as_slice()), 2).unwrap();
    /// assert_eq!((s.mean(), s.std()), (&[2.0f32, 5.0][..], &[1.0f32, 1.0][..]));
    /// assert_eq!(s.value(0, 4.0), 2.0f32);
    /// ```
    pub fn fit_f32<'a, I>(rows: I, features: usize) -> Option<Self>
    where
        I: IntoIterator<Item = &'a [f32]>,
        I::IntoIter: Clone,
    {
        let (rows, count) = checked(rows, features)?;
        let n = count as f32;
        let mean: Vec<f32> = (0..features).map(|c| rows.clone().fold(0.0f32, |m, r| m + r[c] / n)).collect();
        let std = (0..features)
            .map(|c| {
                let var = rows.clone().fold(0.0f32, |s, r| s + (r[c] - mean[c]).powi(2) / n);
                if var.sqrt() > MIN_FEATURE_STD as f32 { var.sqrt() } else { 1.0 }
            })
            .collect();
        Some(Self { mean, std })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitted_rows_come_out_with_mean_0_and_deviation_1() {
        let rows: Vec<[f32; 3]> = (0..50).map(|i| [i as f32, 100.0 - 3.0 * i as f32, 7.0]).collect();
        let s = Standardiser::fit(rows.iter().map(|r| r.as_slice()), 3).unwrap();
        assert_eq!(s.len(), 3);
        let out: Vec<Vec<f64>> = rows.iter().map(|r| s.standardise(r)).collect();
        for c in 0..2 {
            let mean = out.iter().map(|r| r[c]).sum::<f64>() / 50.0;
            let var = out.iter().map(|r| (r[c] - mean).powi(2)).sum::<f64>() / 50.0;
            assert!(mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-12, "feature {c}: mean {mean}, variance {var}");
        }
        assert!(out.iter().all(|r| r[2] == 0.0), "a constant feature is centred, not scaled");
        assert_eq!(s.std()[2], 1.0);
        assert_eq!((s.mean_f32()[0], s.std_f32()[2]), (24.5, 1.0));
    }

    #[test]
    fn the_f32_fit_agrees_with_the_f64_fit_to_f32_precision() {
        let rows: Vec<[f32; 2]> = (0..300).map(|i| [0.37 * i as f32, (0.11 * i as f32).sin()]).collect();
        let (wide, narrow) = (
            Standardiser::fit(rows.iter().map(|r| r.as_slice()), 2).unwrap(),
            Standardiser::fit_f32(rows.iter().map(|r| r.as_slice()), 2).unwrap(),
        );
        for (c, &v) in rows[7].iter().enumerate() {
            assert!((f64::from(narrow.mean()[c]) - wide.mean()[c]).abs() < 1e-4 * wide.std()[c], "mean {c}");
            assert!((f64::from(narrow.std()[c]) / wide.std()[c] - 1.0).abs() < 1e-5, "std {c}");
            let (a, b) = (narrow.value(c, v), wide.value(c, v));
            assert!((f64::from(a) - b).abs() < 1e-4, "value {c}: {a} vs {b}");
        }
        // The floor is the same number in both precisions.
        assert_eq!(MIN_FEATURE_STD as f32, 1e-6f32);
        let flat = [[2.0f32], [2.0]];
        assert_eq!(Standardiser::fit_f32(flat.iter().map(|r| r.as_slice()), 1).unwrap().std(), &[1.0f32]);
    }

    #[test]
    fn short_rows_and_no_rows_are_refused() {
        let rows = [vec![1.0f32, 2.0], vec![3.0]];
        assert!(Standardiser::fit(rows.iter().map(Vec::as_slice), 2).is_none());
        assert!(Standardiser::fit_f32(rows.iter().map(Vec::as_slice), 2).is_none());
        assert!(Standardiser::fit(rows.iter().map(Vec::as_slice), 1).is_some());
        assert!(Standardiser::fit(std::iter::empty::<&[f32]>(), 0).is_none());
    }
}
