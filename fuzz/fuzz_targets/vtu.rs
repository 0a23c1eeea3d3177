//! cargo-fuzz target: the VTK UnstructuredGrid reader (.vtu), through the stable harness's entry point.
#![no_main]

#[path = "../../tests/fuzz/harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::fuzz_one(harness::Target::Vtu, data));
