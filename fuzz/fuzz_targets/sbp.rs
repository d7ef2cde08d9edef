#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| syncal::fuzzing::sbp(data));
