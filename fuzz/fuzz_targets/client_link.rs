//! cargo-fuzz target `client_link`: see `../drivers/client_link.rs`.
#![no_main]

#[path = "../drivers/client_link.rs"]
mod driver;

libfuzzer_sys::fuzz_target!(|data: &[u8]| driver::run(data));
