#![no_main]
//! load_bytes(.., Format::Mrc, ..) on arbitrary bytes: an error or a consistent volume.

use fvr_cli::io::Format;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    fvr_fuzz::check(data, Format::Mrc, &fvr_fuzz::options());
});
