//! What both ends of `--transport quic` must agree on, in one place (feature `quic`):
//! the ALPN id, the QUIC transport settings, and the TLS 1.3 configs. It was written
//! twice, once in `server::quic` and once in `client::quic`. Building a config does
//! no I/O; the sockets and the handshake stay in the two shells.
//!
//! **Crypto provider.** rustls 0.23.48 deprecated `rustls::crypto::ring::default_provider()`
//! (no post-quantum key exchange), and both ends called it under
//! `#[allow(deprecated)]`. The configs here use the supported entry points instead,
//! `ServerConfig`/`ClientConfig::builder_with_protocol_versions`, which take the
//! process-default provider that rustls installs from its crate features. The
//! workspace enables exactly one, `ring` (the aws-lc-rs provider needs a C/cmake
//! build; docs/security.md, "QUIC"), so the provider is the same *ring* one as before
//! (`quic_configs_build_from_the_crate_feature_provider` checks that one is installed
//! and usable; a second provider feature would make rustls refuse to pick, and the test
//! fail).

use std::sync::Arc;
use std::time::Duration;

use rustls::client::danger::ServerCertVerifier;
use rustls::crypto::WebPkiSupportedAlgorithms;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};

/// ALPN protocol id of hapticnet over QUIC.
pub const ALPN: &[u8] = b"hapticnet/0";

/// A connection silent this long is closed, s.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(10);

/// Keep-alive interval (keeps NAT bindings and the idle timer alive), s.
pub const KEEP_ALIVE: Duration = Duration::from_secs(1);

/// Received QUIC datagrams buffered per connection, bytes.
pub const DATAGRAM_RECEIVE_BUFFER_BYTES: usize = 1 << 20;

/// Every hapticnet datagram, authentication trailer included, fits in one QUIC
/// DATAGRAM frame at QUIC's minimum path MTU (1200-byte packets leave ~1150 bytes of
/// payload after header, AEAD tag and frame header).
const _: () =
    assert!(crate::MAX_PACKET_LEN + crate::auth::NONCE_LEN + crate::auth::TAG_LEN <= 1100);

/// Transport settings of both ends: datagrams only, no streams from peers.
pub fn transport_config() -> quinn::TransportConfig {
    let mut t = quinn::TransportConfig::default();
    t.max_concurrent_bidi_streams(0u8.into())
        .max_concurrent_uni_streams(0u8.into())
        .max_idle_timeout(Some(
            quinn::IdleTimeout::try_from(IDLE_TIMEOUT).expect("10 s fits a QUIC varint"),
        ))
        .keep_alive_interval(Some(KEEP_ALIVE))
        .datagram_receive_buffer_size(Some(DATAGRAM_RECEIVE_BUFFER_BYTES));
    t
}

/// The server's TLS 1.3 config: `chain` (end-entity first) and its `key`, no client
/// certificates, ALPN [`ALPN`].
pub fn server_tls(
    chain: Vec<CertificateDer<'static>>,
    key: PrivateKeyDer<'static>,
) -> Result<rustls::ServerConfig, rustls::Error> {
    let mut tls = rustls::ServerConfig::builder_with_protocol_versions(&[&rustls::version::TLS13])
        .with_no_client_auth()
        .with_single_cert(chain, key)?;
    tls.alpn_protocols = vec![ALPN.to_vec()];
    Ok(tls)
}

/// The signature algorithms of the provider [`client_tls`] uses (for a custom
/// certificate verifier that checks handshake signatures).
pub fn signature_algorithms() -> WebPkiSupportedAlgorithms {
    rustls::ClientConfig::builder_with_protocol_versions(&[&rustls::version::TLS13])
        .crypto_provider()
        .signature_verification_algorithms
}

/// The client's TLS 1.3 config: the server certificate is judged by `verifier` alone
/// (hapticnet pins it by its SHA-256), no client certificate, ALPN [`ALPN`].
pub fn client_tls(verifier: Arc<dyn ServerCertVerifier>) -> rustls::ClientConfig {
    let mut tls = rustls::ClientConfig::builder_with_protocol_versions(&[&rustls::version::TLS13])
        .dangerous()
        .with_custom_certificate_verifier(verifier)
        .with_no_client_auth();
    tls.alpn_protocols = vec![ALPN.to_vec()];
    tls
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quic_configs_build_from_the_crate_feature_provider() {
        let algs = signature_algorithms();
        assert!(!algs.supported_schemes().is_empty());
        let provider = rustls::crypto::CryptoProvider::get_default().expect("installed");
        // TLS 1.3 suites are there (AES-GCM and ChaCha20 in ring's default set).
        let names: Vec<String> = provider
            .cipher_suites
            .iter()
            .filter_map(|s| s.tls13().map(|_| format!("{:?}", s.suite())))
            .collect();
        assert!(names.iter().any(|n| n.contains("CHACHA20")), "{names:?}");
        // The transport config builds (its setters panic on nothing here).
        let _ = transport_config();
    }
}
