//! cargo-fuzz target `auth`: see `../drivers/auth.rs`.
#![no_main]

#[path = "../drivers/auth.rs"]
mod driver;

libfuzzer_sys::fuzz_target!(|data: &[u8]| driver::run(data));
