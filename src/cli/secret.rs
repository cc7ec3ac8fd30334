//! `--secret`, `--secret-file` and `HAPTICNET_SECRET`: the session secret both users
//! and the server share (`docs/wire.md`, "Authentication").

use anyhow::{Context, Result};
use clap::Args;
use protocol::auth::Secret;
use std::path::PathBuf;

/// Environment variable holding the session secret (what `hapticnet run` uses, as the
/// environment is not visible in `ps` like arguments are).
pub const SECRET_ENV: &str = "HAPTICNET_SECRET";

/// Where the session secret comes from. Without any, the system runs
/// unauthenticated and warns.
#[derive(Debug, Clone, Args)]
pub struct SecretArgs {
    /// Session secret (visible to other local users in `ps`; prefer --secret-file or
    /// HAPTICNET_SECRET).
    #[arg(long)]
    pub secret: Option<String>,
    /// File whose content is the session secret (a trailing newline is ignored).
    #[arg(long, conflicts_with = "secret")]
    pub secret_file: Option<PathBuf>,
}

impl SecretArgs {
    /// The secret: `--secret-file`, else `--secret`, else `HAPTICNET_SECRET`, else none.
    pub fn resolve(&self) -> Result<Option<Secret>> {
        let bytes: Vec<u8> = if let Some(p) = &self.secret_file {
            let mut b = std::fs::read(p).with_context(|| format!("read {}", p.display()))?;
            use std::os::unix::fs::PermissionsExt;
            if std::fs::metadata(p).is_ok_and(|m| m.permissions().mode() & 0o077 != 0) {
                tracing::warn!("{} is readable by other users; chmod 600 it", p.display());
            }
            while b.last().is_some_and(|c| *c == b'\n' || *c == b'\r') {
                b.pop();
            }
            b
        } else if let Some(s) = &self.secret {
            s.clone().into_bytes()
        } else if let Some(s) = std::env::var_os(SECRET_ENV) {
            s.into_encoded_bytes()
        } else {
            return Ok(None);
        };
        Secret::new(bytes)
            .map(Some)
            .context("the session secret must not be empty")
    }
}
