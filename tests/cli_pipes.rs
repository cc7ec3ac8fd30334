//! The binary behaves like a Unix tool when its stdout is a closed pipe
//! (`hapticnet predict ... | head -1`): it ends without a panic message.
mod common;
use common::bin;
use std::process::{Command, Stdio};

#[test]
fn a_closed_stdout_pipe_ends_the_program_without_a_panic() {
    let (reader, writer) = std::io::pipe().unwrap();
    // The read end is closed before the program starts: its first print gets EPIPE.
    drop(reader);
    let out = Command::new(bin())
        .args([
            "predict", "--k", "30", "--ke", "1", "--be", "14.8", "--delay", "2",
        ])
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.status.success(), "it cannot have printed its answer");
}
