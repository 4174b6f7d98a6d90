//! Every read path of a recording: see `crackrig_fuzz::mcap_read`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = crackrig_fuzz::mcap_read(data);
});
