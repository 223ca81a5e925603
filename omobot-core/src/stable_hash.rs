//! The one stable hash of the workspace: FNV-1a (64 bit), the same on every platform and Rust
//! version, for seeding per-item random draws from names (unlike `std`'s `DefaultHasher`).

/// FNV-1a as a [`std::hash::Hasher`], optionally seeded.
///
/// ```
/// use std::hash::Hasher;
/// let mut h = omobot_core::Fnv1a::default();
/// h.write(b"a");
/// assert_eq!(h.finish(), 0xaf63_dc4c_8601_ec8c); // the published FNV-1a test vector for "a"
/// assert_eq!(omobot_core::fnv1a_64(b"a"), 0xaf63_dc4c_8601_ec8c);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1a(u64);

/// The FNV-1a offset basis.
const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
/// The FNV-1a prime.
const PRIME: u64 = 0x0000_0100_0000_01b3;

impl Default for Fnv1a {
    fn default() -> Self {
        Self(OFFSET_BASIS)
    }
}

impl Fnv1a {
    /// A hasher whose start state is the offset basis XOR `seed`.
    pub fn with_seed(seed: u64) -> Self {
        Self(OFFSET_BASIS ^ seed)
    }
}

impl std::hash::Hasher for Fnv1a {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(PRIME);
        }
    }
}

/// FNV-1a of `bytes`.
pub fn fnv1a_64(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::default();
    std::hash::Hasher::write(&mut h, bytes);
    std::hash::Hasher::finish(&h)
}
