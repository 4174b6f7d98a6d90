//! The NDJSON and CSV encoders of `crackrig replay`: see `crackrig_fuzz::replay_encode`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = crackrig_fuzz::replay_encode(data);
});
