//! Scenario files and `--set` lines: see `crackrig_fuzz::scenario`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = crackrig_fuzz::scenario(data);
});
