//! The simulator's photos: lists of photos of upright and of fallen people. Building the lists
//! from a labelled dataset is the caller's business (the CLI reads `omobot-eval` datasets).

use std::path::PathBuf;

use crate::landmarks::PersonState;

/// Photos by kind.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImageBank {
    /// Photos of standing, walking or sitting people.
    pub upright: Vec<PathBuf>,
    /// Photos of people lying on the floor.
    pub fallen: Vec<PathBuf>,
}

impl ImageBank {
    /// A bank from labelled photos (`true`: fallen).
    pub fn from_labelled(photos: impl IntoIterator<Item = (PathBuf, bool)>) -> Self {
        let mut bank = Self::default();
        for (path, fallen) in photos {
            if fallen { bank.fallen.push(path) } else { bank.upright.push(path) }
        }
        bank
    }

    /// Whether the bank has no photo at all.
    pub fn is_empty(&self) -> bool {
        self.upright.is_empty() && self.fallen.is_empty()
    }

    /// A photo of the kind, the same for the same `(seed, key)`.
    pub fn pick(&self, state: PersonState, seed: u64, key: impl std::hash::Hash) -> Option<PathBuf> {
        let list = match state {
            PersonState::Upright => &self.upright,
            PersonState::Fallen => &self.fallen,
        };
        if list.is_empty() {
            return None;
        }
        // FNV-1a over the key's hash input: stable across runs and platforms.
        let mut h = omobot_core::Fnv1a::with_seed(seed);
        key.hash(&mut h);
        Some(list[(std::hash::Hasher::finish(&h) % list.len() as u64) as usize].clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labelled_photos_are_split_and_picks_are_stable() {
        let bank = ImageBank::from_labelled([("a.jpg".into(), false), ("fall1.jpg".into(), true), ("b.jpg".into(), false)]);
        assert_eq!(bank.upright, vec![PathBuf::from("a.jpg"), PathBuf::from("b.jpg")]);
        assert_eq!(bank.fallen, vec![PathBuf::from("fall1.jpg")]);
        let first = bank.pick(PersonState::Upright, 7, (1, 2));
        assert!(first.is_some());
        assert_eq!(bank.pick(PersonState::Upright, 7, (1, 2)), first);
        assert_eq!(bank.pick(PersonState::Fallen, 7, 0), Some(PathBuf::from("fall1.jpg")));
        assert!(ImageBank::default().pick(PersonState::Fallen, 7, 0).is_none());
        assert!(ImageBank::default().is_empty() && !bank.is_empty());
    }
}
