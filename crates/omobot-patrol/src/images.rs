//! The simulator's photos: a folder split into photos of upright and of fallen people, from a
//! labelled dataset layout (see `omobot-eval`) or, for a plain folder, from the file names
//! (`fall…` is fallen, anything else upright).

use std::path::{Path, PathBuf};

use omobot_eval::{ClassMap, Dataset, DatasetError, label_from_file_name};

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
    /// Reads a folder (or a dataset manifest).
    pub fn from_path(path: &Path) -> Result<Self, DatasetError> {
        match Dataset::open(path, None, ClassMap::default()) {
            Ok(ds) => {
                let mut bank = Self::default();
                for s in ds.samples {
                    if s.fallen { bank.fallen.push(s.path) } else { bank.upright.push(s.path) }
                }
                Ok(bank)
            }
            Err(DatasetError::UnknownLayout(_)) => {
                let mut bank = Self::default();
                let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                    .map_err(|e| DatasetError::Unreadable { path: path.to_path_buf(), reason: e.to_string() })?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| {
                        p.extension()
                            .and_then(|e| e.to_str())
                            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "jpg" | "jpeg" | "png"))
                    })
                    .collect();
                files.sort();
                for f in files {
                    let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                    if label_from_file_name(&name) == Some(true) { bank.fallen.push(f) } else { bank.upright.push(f) }
                }
                if bank.upright.is_empty() && bank.fallen.is_empty() {
                    return Err(DatasetError::Empty(path.to_path_buf()));
                }
                Ok(bank)
            }
            Err(e) => Err(e),
        }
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
        struct Fnv(u64);
        impl std::hash::Hasher for Fnv {
            fn finish(&self) -> u64 {
                self.0
            }
            fn write(&mut self, bytes: &[u8]) {
                for b in bytes {
                    self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(0x100_0000_01b3);
                }
            }
        }
        let mut h = Fnv(0xcbf2_9ce4_8422_2325 ^ seed);
        key.hash(&mut h);
        Some(list[(std::hash::Hasher::finish(&h) % list.len() as u64) as usize].clone())
    }
}
