//! cargo-fuzz target: the gzipped NIfTI reader (.nii.gz; the input is the content, gzipped unless it is gzip already), through the stable harness's entry point.
#![no_main]

#[path = "../../tests/fuzz/harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::fuzz_one(harness::Target::NiftiGz, data));
