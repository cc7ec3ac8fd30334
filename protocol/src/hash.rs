//! FNV-1a 64 and the session-config hash.

use crate::message::SessionConfig;

/// FNV-1a 64 offset basis.
pub const FNV_OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a 64 prime (2^40 + 2^8 + 0xb3).
pub const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a 64 of `bytes`: start from [`FNV_OFFSET_BASIS`]; for each byte, XOR it into the
/// low 8 bits, then multiply by [`FNV_PRIME`] modulo 2^64.
pub const fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = FNV_OFFSET_BASIS;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(FNV_PRIME);
        i += 1;
    }
    h
}

/// A wincode sink that folds the bytes into an FNV-1a 64 state instead of storing them.
struct Fnv(u64);

impl wincode::io::Writer for Fnv {
    fn write(&mut self, src: &[u8]) -> Result<(), wincode::io::WriteError> {
        for &b in src {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(FNV_PRIME);
        }
        Ok(())
    }
}

/// The wire layout ([`crate::codec::WIRE`]) without the length cap, so that hashing any
/// config is total. The cap never changes the bytes written, only whether they are.
const HASH: wincode::config::Configuration<true, { usize::MAX }> =
    wincode::config::Configuration::default().disable_preallocation_size_limit();

/// The session-config hash carried in every header: [`fnv1a64`] over the config's
/// encoded bytes, i.e. exactly the bytes that follow the slot byte in a Welcome body
/// (`docs/wire.md`, "SessionConfig"). Computed without allocating.
pub fn config_hash(config: &SessionConfig) -> u64 {
    let mut h = Fnv(FNV_OFFSET_BASIS);
    // Cannot fail: the sink is infallible and the config has no length limit here.
    let _ = wincode::config::serialize_into(&mut h, config, HASH);
    h.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
