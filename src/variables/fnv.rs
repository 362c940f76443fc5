//! FNV-1a, 64 bit (Fowler, Noll, Vo): the one hash of the crate, behind
//! the model's GUID (a hash of the variable table, see
//! [`super::model_description::guid_of`]) and the checksum of serialized
//! FMU states.
//!
//! Written by hand (five lines, no dependency; the `fnv` crate offers it
//! as a `std::hash::Hasher`, whose `write` of a byte slice is the same
//! loop): each step `h = (h ^ byte) * prime` is a bijection of `h` for a
//! fixed byte (the prime is odd), so changing any single byte of a text
//! always changes its hash.

/// The standard 64-bit offset basis.
pub const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// The 64-bit FNV prime.
const PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a 64 of `bytes`, starting from `basis` ([`OFFSET_BASIS`] for the
/// standard hash; another basis gives an independent second hash).
pub fn fnv1a64(basis: u64, bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(basis, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published FNV-1a 64 test vectors (the empty string is the
    /// offset basis; "a" and "foobar" from the reference implementation's
    /// test suite).
    #[test]
    fn matches_the_published_test_vectors() {
        assert_eq!(fnv1a64(OFFSET_BASIS, b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(OFFSET_BASIS, b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(OFFSET_BASIS, b"foobar"), 0x8594_4171_f739_67e8);
    }
}
