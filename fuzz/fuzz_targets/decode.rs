//! cargo-fuzz target `decode`: see `../drivers/decode.rs`.
#![no_main]

#[path = "../drivers/decode.rs"]
mod driver;

libfuzzer_sys::fuzz_target!(|data: &[u8]| driver::run(data));
