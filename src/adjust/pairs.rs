//! Maps keyed by block pairs, with a multiply–rotate hash (the FxHash scheme) instead of
//! the standard SipHash: the keys are small integers the program makes itself, never
//! input an attacker chooses, and the reliability pass looks up millions of them.

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// FxHash: per word, h = (h.rotate_left(5) ^ word) · K.
#[derive(Default, Clone, Copy)]
pub struct PairHasher(u64);

const K: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl Hasher for PairHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut w = [0u8; 8];
            w[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(w));
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(K);
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(u64::from(v));
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

pub type PairMap<K, V> = HashMap<K, V, BuildHasherDefault<PairHasher>>;
pub type PairSet<K> = HashSet<K, BuildHasherDefault<PairHasher>>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_maps_store_and_find_every_key() {
        let mut m: PairMap<(usize, usize), usize> = PairMap::default();
        for a in 0..300 {
            for b in a..a + 40 {
                m.insert((a, b), a * 1000 + b);
            }
        }
        assert_eq!(m.len(), 300 * 40);
        assert_eq!(m.get(&(17, 40)), Some(&17040));
        assert_eq!(m.get(&(40, 17)), None);
        // Nearby keys spread over the hash space.
        let h = |k: (usize, usize)| {
            use std::hash::BuildHasher;
            BuildHasherDefault::<PairHasher>::default().hash_one(k)
        };
        assert_ne!(h((1, 2)), h((2, 1)));
        assert_ne!(h((0, 1)) >> 57, h((0, 2)) >> 57);
    }
}
