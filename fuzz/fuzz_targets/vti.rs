//! cargo-fuzz target: the VTK ImageData reader (.vti), through the stable harness's entry point.
#![no_main]

#[path = "../../tests/fuzz/harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::fuzz_one(harness::Target::Vti, data));
