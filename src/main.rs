//! `hapticnet`: the command-line front end. Subcommands are thin shells over the
//! `sim`, `server` and `client` crates.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    // Like other Unix tools, end quietly when stdout is a closed pipe
    // (`hapticnet predict ... | head -3`) instead of panicking in `println!`: Rust
    // ignores SIGPIPE by default, and every print would then fail with EPIPE.
    // SAFETY: signal(2) with SIG_DFL at startup, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    cli::init_tracing(args.verbose);
    match cli::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
