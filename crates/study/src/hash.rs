//! The one hash of the crate's files and identities.

/// FNV-1a, 64 bits: a hash whose value is fixed by its definition, so results written
/// by one build are recognised by the next.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
