#![no_main]
// The target's body lives in the library (distray::fuzzing), so tests/it/fuzz_corpus.rs replays
// the same code over the committed corpus without cargo-fuzz.
libfuzzer_sys::fuzz_target!(|data: &[u8]| distray::fuzzing::receive(data));
