#![no_main]
//! load_bytes(.., Format::Raw, ..): the first 12 bytes choose the layout (dims, sample type,
//! endianness, offset), the rest is the file.

use fvr_cli::io::{Endian, Format, LoadOptions, RawSpec, SampleType};
use libfuzzer_sys::fuzz_target;

const TYPES: [SampleType; 11] = [
    SampleType::I8,
    SampleType::U8,
    SampleType::I16,
    SampleType::U16,
    SampleType::I32,
    SampleType::U32,
    SampleType::I64,
    SampleType::U64,
    SampleType::F16,
    SampleType::F32,
    SampleType::F64,
];

fuzz_target!(|data: &[u8]| {
    if data.len() < 12 {
        return;
    }
    let (head, body) = data.split_at(12);
    // Dims up to 2^16 per axis (the product can exceed the budget, which must be refused).
    let d = |i: usize| u16::from_le_bytes([head[i], head[i + 1]]) as usize;
    let spec = RawSpec {
        dims: [d(0), d(2), d(4)],
        dtype: TYPES[head[6] as usize % TYPES.len()],
        endian: if head[7] & 1 == 0 {
            Endian::Little
        } else {
            Endian::Big
        },
        offset: u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as u64,
    };
    let opts = LoadOptions {
        raw: Some(spec),
        ..fvr_fuzz::options()
    };
    fvr_fuzz::check(body, Format::Raw, &opts);
});
