#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| syncal::fuzzing::sfm_models(data));
