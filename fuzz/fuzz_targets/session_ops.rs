//! cargo-fuzz target `session_ops`: see `../drivers/session_ops.rs`.
#![no_main]

#[path = "../drivers/session_ops.rs"]
mod driver;

libfuzzer_sys::fuzz_target!(|data: &[u8]| driver::run(data));
