//! The client's QUIC link: one connection to the server over TLS 1.3, the server's
//! certificate pinned by the SHA-256 of its end-entity certificate (no CA, no name
//! check: the pin is the identity), and the hapticnet datagrams carried as QUIC
//! DATAGRAM frames. [`crate::session`] runs the same join and loop over it as over
//! UDP.

use rustls::client::danger::{HandshakeSignatureValid, ServerCertVerified, ServerCertVerifier};
use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, ServerName, UnixTime};
use rustls::{DigitallySignedStruct, SignatureScheme};
use sha2::{Digest, Sha256};
use std::net::SocketAddr;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// ALPN protocol id of hapticnet over QUIC (defined once, in `protocol::quic`).
pub use protocol::quic::ALPN;

/// Why a QUIC link could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum QuicError {
    /// `--server-cert-sha256` is not 64 hex digits.
    #[error("server certificate fingerprint: expected 64 hex digits (SHA-256), got '{0}'")]
    BadFingerprint(String),
    /// The pinned certificate file could not be read.
    #[error("{0}: {1}")]
    Pem(String, String),
    /// The server presented a certificate other than the pinned one.
    #[error(
        "server certificate does not match the pin: expected sha256 {expected}, server \
         presented {got} (wrong server, or a machine in the middle); connection refused"
    )]
    Mismatch {
        /// The pinned fingerprint, hex.
        expected: String,
        /// The fingerprint the server presented, hex.
        got: String,
    },
    /// The QUIC handshake or the connection failed.
    #[error("QUIC: {0}")]
    Connect(String),
    /// No handshake within the join timeout.
    #[error(
        "no QUIC handshake with {0} within {1:?} (is the server running with --transport quic?)"
    )]
    Timeout(SocketAddr, Duration),
    /// TLS config trouble.
    #[error("TLS config: {0}")]
    Tls(#[from] rustls::Error),
    /// Socket trouble.
    #[error("network: {0}")]
    Io(#[from] std::io::Error),
}

/// Parses a SHA-256 fingerprint: 64 hex digits, `:` separators allowed.
pub fn parse_sha256(s: &str) -> Result<[u8; 32], QuicError> {
    let digits: String = s.trim().chars().filter(|&c| c != ':').collect();
    let bad = || QuicError::BadFingerprint(s.to_string());
    if digits.len() != 64 || !digits.is_ascii() {
        return Err(bad());
    }
    let mut out = [0u8; 32];
    for (i, o) in out.iter_mut().enumerate() {
        *o = u8::from_str_radix(&digits[2 * i..2 * i + 2], 16).map_err(|_| bad())?;
    }
    Ok(out)
}

/// SHA-256 of the first certificate of a PEM file (the one a server built from that
/// file presents).
pub fn sha256_of_pem(path: &Path) -> Result<[u8; 32], QuicError> {
    let pem = |e: &dyn std::fmt::Display| QuicError::Pem(path.display().to_string(), e.to_string());
    let first = CertificateDer::pem_file_iter(path)
        .map_err(|e| pem(&e))?
        .next()
        .ok_or_else(|| pem(&"no certificate in the file"))?
        .map_err(|e| pem(&e))?;
    Ok(Sha256::digest(first.as_ref()).into())
}

/// Accepts exactly the server certificate whose DER has the pinned SHA-256, and
/// checks the handshake signatures with it (so the server must hold its key).
#[derive(Debug)]
struct PinVerifier {
    want: [u8; 32],
    algs: rustls::crypto::WebPkiSupportedAlgorithms,
    /// The fingerprint of a refused certificate, for the error message.
    seen: Mutex<Option<[u8; 32]>>,
}

impl ServerCertVerifier for PinVerifier {
    fn verify_server_cert(
        &self,
        end_entity: &CertificateDer<'_>,
        _intermediates: &[CertificateDer<'_>],
        _server_name: &ServerName<'_>,
        _ocsp_response: &[u8],
        _now: UnixTime,
    ) -> Result<ServerCertVerified, rustls::Error> {
        let got: [u8; 32] = Sha256::digest(end_entity.as_ref()).into();
        // Not secret: a plain comparison is fine.
        if got == self.want {
            Ok(ServerCertVerified::assertion())
        } else {
            if let Ok(mut s) = self.seen.lock() {
                *s = Some(got);
            }
            Err(rustls::Error::InvalidCertificate(
                rustls::CertificateError::ApplicationVerificationFailure,
            ))
        }
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls12_signature(message, cert, dss, &self.algs)
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls13_signature(message, cert, dss, &self.algs)
    }

    fn supported_verify_schemes(&self) -> Vec<SignatureScheme> {
        self.algs.supported_schemes()
    }
}

/// An open QUIC link: the endpoint (kept alive with it) and the connection.
#[derive(Debug)]
pub struct QuicLink {
    /// The client endpoint.
    pub endpoint: quinn::Endpoint,
    /// The connection to the server.
    pub conn: quinn::Connection,
}

impl QuicLink {
    /// Closes the connection, first giving the last datagrams (the closing Leave)
    /// `linger` to go out, and waits briefly for the close to be sent.
    pub async fn close(self, linger: Duration) {
        let _ = tokio::time::timeout(linger, self.conn.closed()).await;
        self.conn.close(0u32.into(), b"done");
        let _ = tokio::time::timeout(Duration::from_millis(500), self.endpoint.wait_idle()).await;
    }
}

/// Connects to `target` (the server, or the impairment proxy in front of it) and
/// completes the TLS handshake, accepting only the certificate pinned by `pin`.
pub async fn connect(
    target: SocketAddr,
    pin: [u8; 32],
    timeout: Duration,
) -> Result<QuicLink, QuicError> {
    let bind: SocketAddr = if target.is_ipv4() {
        "0.0.0.0:0".parse().expect("literal")
    } else {
        "[::]:0".parse().expect("literal")
    };
    let mut endpoint = quinn::Endpoint::client(bind)?;
    let verifier = Arc::new(PinVerifier {
        want: pin,
        algs: protocol::quic::signature_algorithms(),
        seen: Mutex::new(None),
    });
    // ALPN, transport and TLS settings are the server's too: `protocol::quic`.
    let tls = protocol::quic::client_tls(verifier.clone());
    let crypto = quinn::crypto::rustls::QuicClientConfig::try_from(tls)
        .map_err(|e| QuicError::Connect(e.to_string()))?;
    let mut cc = quinn::ClientConfig::new(Arc::new(crypto));
    cc.transport_config(Arc::new(protocol::quic::transport_config()));
    endpoint.set_default_client_config(cc);
    let connecting = endpoint
        .connect(target, "localhost")
        .map_err(|e| QuicError::Connect(e.to_string()))?;
    let conn = match tokio::time::timeout(timeout, connecting).await {
        Err(_) => return Err(QuicError::Timeout(target, timeout)),
        Ok(Err(e)) => {
            if let Some(got) = verifier.seen.lock().ok().and_then(|s| *s) {
                return Err(QuicError::Mismatch {
                    expected: protocol::auth::hex(&pin),
                    got: protocol::auth::hex(&got),
                });
            }
            return Err(QuicError::Connect(e.to_string()));
        }
        Ok(Ok(c)) => c,
    };
    if conn.max_datagram_size().is_none() {
        return Err(QuicError::Connect(
            "the server does not accept QUIC datagrams".into(),
        ));
    }
    Ok(QuicLink { endpoint, conn })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprints_parse_with_or_without_colons() {
        let h = "00".repeat(31) + "ff";
        assert_eq!(parse_sha256(&h).unwrap()[31], 0xff);
        let colons: Vec<String> = (0..32).map(|_| "ab".to_string()).collect();
        assert_eq!(parse_sha256(&colons.join(":")).unwrap(), [0xab; 32]);
        for bad in ["", "xyz", &"0".repeat(63), &"g".repeat(64), &"é".repeat(32)] {
            assert!(parse_sha256(bad).is_err(), "{bad}");
        }
    }
}
