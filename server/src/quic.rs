//! The QUIC shell: the same hapticnet datagrams (protocol encoding, HMAC trailer when
//! a secret is set) carried as QUIC DATAGRAM frames, one connection per client, over
//! TLS 1.3 with a server certificate the clients pin by its SHA-256.
//!
//! Each accepted connection gets a task that forwards its datagrams, tagged with the
//! connection's address at accept time, into one bounded queue; the server loop
//! ([`crate::net`]) reads that queue as if it were a UDP socket and answers through
//! the connection of that address. The address is only a key: QUIC keeps a
//! connection across a client's address change, so a slot stays bound to it.

use crate::net::{serve_on, Datagrams, ServerOptions, ServerStats};
use bytes::Bytes;
use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer, PrivatePkcs8KeyDer};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::future::Future;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::mpsc;

/// Most QUIC connections at once (handshakes included); more are refused.
pub const MAX_CONNECTIONS: usize = 256;

/// Datagrams queued between the connection tasks and the server loop; a full queue
/// drops (like a full UDP receive buffer).
const QUEUE: usize = 4096;

/// Why the QUIC side could not start.
#[derive(Debug, thiserror::Error)]
pub enum QuicError {
    /// Generating the self-signed certificate failed.
    #[error("certificate generation: {0}")]
    Generate(#[from] rcgen::Error),
    /// A PEM file could not be read or parsed.
    #[error("{0}: {1}")]
    Pem(String, String),
    /// rustls refused the certificate or key.
    #[error("TLS config: {0}")]
    Tls(#[from] rustls::Error),
    /// quinn refused the TLS config.
    #[error("QUIC config: {0}")]
    Config(String),
    /// Socket trouble.
    #[error("network: {0}")]
    Io(#[from] std::io::Error),
}

/// The server's certificate chain and key, and the SHA-256 of the end-entity
/// certificate that clients pin.
#[derive(Debug)]
pub struct ServerCert {
    chain: Vec<CertificateDer<'static>>,
    key: PrivateKeyDer<'static>,
    sha256: [u8; 32],
}

impl ServerCert {
    /// A fresh self-signed certificate for `localhost` (new key every start: clients
    /// pin the fingerprint printed at startup).
    pub fn self_signed() -> Result<ServerCert, QuicError> {
        let ck = rcgen::generate_simple_self_signed(vec!["localhost".to_string()])?;
        let der = ck.cert.der().clone();
        let key = PrivateKeyDer::Pkcs8(PrivatePkcs8KeyDer::from(ck.key_pair.serialize_der()));
        Ok(ServerCert::new(vec![der], key))
    }

    /// Loads a PEM certificate chain (end-entity first) and a PEM private key.
    pub fn load(cert: &Path, key: &Path) -> Result<ServerCert, QuicError> {
        let pem = |p: &Path, e: &dyn std::fmt::Display| {
            QuicError::Pem(p.display().to_string(), e.to_string())
        };
        let chain = CertificateDer::pem_file_iter(cert)
            .map_err(|e| pem(cert, &e))?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| pem(cert, &e))?;
        if chain.is_empty() {
            return Err(pem(cert, &"no certificate in the file"));
        }
        let key = PrivateKeyDer::from_pem_file(key).map_err(|e| pem(key, &e))?;
        Ok(ServerCert::new(chain, key))
    }

    fn new(chain: Vec<CertificateDer<'static>>, key: PrivateKeyDer<'static>) -> ServerCert {
        let sha256 = Sha256::digest(chain[0].as_ref()).into();
        ServerCert { chain, key, sha256 }
    }

    /// SHA-256 of the end-entity certificate (DER).
    pub fn sha256(&self) -> [u8; 32] {
        self.sha256
    }

    /// [`Self::sha256`] as lowercase hex (what `--server-cert-sha256` takes).
    pub fn sha256_hex(&self) -> String {
        protocol::auth::hex(&self.sha256)
    }
}

/// A QUIC endpoint listening on `addr` with `cert` (TLS 1.3, `protocol::quic`).
pub fn endpoint(addr: SocketAddr, cert: &ServerCert) -> Result<quinn::Endpoint, QuicError> {
    // ALPN, transport and TLS settings are the client's too: `protocol::quic`.
    let tls = protocol::quic::server_tls(cert.chain.clone(), cert.key.clone_key())?;
    let crypto = quinn::crypto::rustls::QuicServerConfig::try_from(tls)
        .map_err(|e| QuicError::Config(e.to_string()))?;
    let mut sc = quinn::ServerConfig::with_crypto(Arc::new(crypto));
    sc.transport_config(Arc::new(protocol::quic::transport_config()));
    Ok(quinn::Endpoint::server(sc, addr)?)
}

type Conns = Arc<Mutex<HashMap<SocketAddr, quinn::Connection>>>;

/// The server loop's view of the endpoint: the queue of received datagrams and the
/// live connections by address.
struct QuicDatagrams {
    rx: mpsc::Receiver<(SocketAddr, Bytes)>,
    conns: Conns,
}

impl Datagrams for QuicDatagrams {
    async fn recv_dgram(&mut self, buf: &mut [u8]) -> std::io::Result<(usize, SocketAddr)> {
        loop {
            let Some((from, d)) = self.rx.recv().await else {
                return Err(std::io::Error::other("QUIC endpoint closed"));
            };
            // Longer than any valid packet: dropped (a UDP socket would truncate it).
            if d.len() <= buf.len() {
                buf[..d.len()].copy_from_slice(&d);
                return Ok((d.len(), from));
            }
        }
    }

    async fn send_dgram(&self, bytes: &[u8], to: SocketAddr) -> std::io::Result<()> {
        let conn = self.conns.lock().ok().and_then(|m| m.get(&to).cloned());
        match conn {
            Some(c) => c
                .send_datagram(Bytes::copy_from_slice(bytes))
                .map_err(std::io::Error::other),
            None => Err(std::io::Error::other(format!("no QUIC connection to {to}"))),
        }
    }
}

/// Serves over QUIC on `endpoint` until `shutdown` resolves; flushes every recording
/// and closes the endpoint.
pub async fn serve_quic(
    endpoint: quinn::Endpoint,
    opts: ServerOptions,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<ServerStats> {
    let (tx, rx) = mpsc::channel(QUEUE);
    let conns: Conns = Arc::default();
    let accept = tokio::spawn(accept_loop(endpoint.clone(), tx, conns.clone()));
    let mut d = QuicDatagrams { rx, conns };
    let stats = serve_on(&mut d, opts, shutdown).await;
    // Let the closing Leaves go out before the connections are closed.
    tokio::time::sleep(Duration::from_millis(50)).await;
    accept.abort();
    endpoint.close(0u32.into(), b"server shutdown");
    let _ = tokio::time::timeout(Duration::from_secs(1), endpoint.wait_idle()).await;
    stats
}

async fn accept_loop(
    endpoint: quinn::Endpoint,
    tx: mpsc::Sender<(SocketAddr, Bytes)>,
    conns: Conns,
) {
    let live = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    while let Some(incoming) = endpoint.accept().await {
        if live.load(std::sync::atomic::Ordering::Relaxed) >= MAX_CONNECTIONS {
            incoming.refuse();
            continue;
        }
        live.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let (tx, conns, live) = (tx.clone(), conns.clone(), live.clone());
        tokio::spawn(async move {
            if let Ok(conn) = incoming.await {
                let from = conn.remote_address();
                tracing::info!("QUIC connection from {from}");
                if let Ok(mut m) = conns.lock() {
                    m.insert(from, conn.clone());
                }
                while let Ok(d) = conn.read_datagram().await {
                    let _ = tx.try_send((from, d));
                }
                if let Ok(mut m) = conns.lock() {
                    if m.get(&from)
                        .is_some_and(|c| c.stable_id() == conn.stable_id())
                    {
                        m.remove(&from);
                    }
                }
            }
            live.fetch_sub(1, std::sync::atomic::Ordering::Relaxed);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn self_signed_fingerprint_is_the_sha256_of_its_der() {
        let c = ServerCert::self_signed().unwrap();
        let want: [u8; 32] = Sha256::digest(c.chain[0].as_ref()).into();
        assert_eq!(c.sha256(), want);
        assert_eq!(c.sha256_hex().len(), 64);
        // A fresh key and certificate every time.
        assert_ne!(ServerCert::self_signed().unwrap().sha256(), c.sha256());
    }

    #[test]
    fn bad_pem_files_are_errors_not_panics() {
        let dir = std::env::temp_dir().join(format!("hnet-quic-pem-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let junk = dir.join("junk.pem");
        std::fs::write(&junk, "not a certificate").unwrap();
        let missing = dir.join("missing.pem");
        assert!(ServerCert::load(&missing, &missing).is_err());
        assert!(ServerCert::load(&junk, &junk).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
