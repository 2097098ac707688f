//! A file's bytes, plain or gzip-compressed as a whole (`.nii.gz`, `.map.gz`, `.ent.gz`, ...).
//!
//! In: the raw bytes. Out: the (decompressed) prefix a reader asks for. A gzip stream is
//! inflated lazily and never past what the reader asks for, so the decompressed size is capped
//! by what the header declares (a gzip bomb costs no more than an honest file of the declared
//! size, and that size has already passed the `max_bytes` check). RFC 1952 streams of one or
//! more members are accepted; each member's CRC is checked once the stream is read to its end.

use flate2::bufread::MultiGzDecoder;
use std::io::{ErrorKind, Read};

/// Deflate cannot expand data by more than about 1032:1, so this bounds what a stream can
/// really hold; reserving more than that for a hostile header's claim would be wasted memory.
const MAX_DEFLATE_RATIO: usize = 1032;

/// Is this the start of a gzip stream (magic 1f 8b, method 8 = deflate)?
pub fn is_gzip(bytes: &[u8]) -> bool {
    bytes.starts_with(&[0x1f, 0x8b, 0x08])
}

pub struct Input<'a> {
    plain: &'a [u8],
    gz: Option<Gz<'a>>,
}

struct Gz<'a> {
    decoder: MultiGzDecoder<&'a [u8]>,
    out: Vec<u8>,
    at_end: bool,
    compressed_len: usize,
}

impl<'a> Input<'a> {
    /// `gzip` says whether `bytes` is a gzip stream to inflate; readers decide, because only
    /// they know whether their own magic rules the gzip magic out.
    pub fn new(bytes: &'a [u8], gzip: bool) -> Self {
        let gz = gzip.then(|| Gz {
            decoder: MultiGzDecoder::new(bytes),
            out: Vec::new(),
            at_end: false,
            compressed_len: bytes.len(),
        });
        Input { plain: bytes, gz }
    }

    /// The first `n` bytes, or all of them if the (decompressed) file is shorter.
    pub fn prefix(&mut self, n: usize) -> Result<&[u8], String> {
        match &mut self.gz {
            None => Ok(&self.plain[..n.min(self.plain.len())]),
            Some(gz) => {
                gz.fill(n)?;
                Ok(&gz.out[..n.min(gz.out.len())])
            }
        }
    }

    /// Bytes `[0, end)`, or fewer if the file is shorter (the caller reports that, knowing what
    /// the bytes were meant to hold). Trailing bytes of a plain file are ignored, but a gzip
    /// stream must end exactly at `end`: anything longer is an error, read no further than one
    /// byte past `end`. `limit_name` says where `end` came from, for that message.
    pub fn upto(&mut self, end: usize, limit_name: &str) -> Result<&[u8], String> {
        match &mut self.gz {
            None => Ok(&self.plain[..end.min(self.plain.len())]),
            Some(gz) => {
                gz.fill(end)?;
                if gz.out.len() > end || (!gz.at_end && gz.read_one()?) {
                    return Err(format!(
                        "the gzip stream inflates to more than {end} bytes ({limit_name})"
                    ));
                }
                Ok(&gz.out)
            }
        }
    }
}

impl Gz<'_> {
    /// Inflates until at least `n` bytes are out or the stream ends.
    fn fill(&mut self, n: usize) -> Result<(), String> {
        if self.at_end || self.out.len() >= n {
            return Ok(());
        }
        let want = n - self.out.len();
        let plausible = self.compressed_len.saturating_mul(MAX_DEFLATE_RATIO);
        self.out
            .reserve(want.min(plausible.saturating_sub(self.out.len())));
        let got = (&mut self.decoder)
            .take(want as u64)
            .read_to_end(&mut self.out)
            .map_err(gzip_error)?;
        if got < want {
            self.at_end = true;
        }
        Ok(())
    }

    /// Whether one more byte exists. Reading it also makes the decoder reach the member's
    /// trailer and check its CRC.
    fn read_one(&mut self) -> Result<bool, String> {
        let mut b = [0u8; 1];
        loop {
            match self.decoder.read(&mut b) {
                Ok(0) => {
                    self.at_end = true;
                    return Ok(false);
                }
                Ok(_) => return Ok(true),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(gzip_error(e)),
            }
        }
    }
}

fn gzip_error(e: std::io::Error) -> String {
    format!("corrupt or truncated gzip data: {e}")
}

#[cfg(test)]
mod tests {
    use super::super::test_util::gz;
    use super::*;
    use flate2::write::GzEncoder;
    use std::io::Write;

    #[test]
    fn gzip_must_end_where_declared() {
        let data: Vec<u8> = (0..1000u32).map(|i| i as u8).collect();
        let z = gz(&data);
        assert!(is_gzip(&z));
        let mut inp = Input::new(&z, true);
        assert_eq!(inp.prefix(10).unwrap(), &data[..10]);
        assert_eq!(inp.upto(1000, "test").unwrap(), &data[..]);
        let mut inp = Input::new(&z, true);
        let e = inp.upto(999, "declared").unwrap_err();
        assert!(e.contains("more than 999 bytes (declared)"), "{e}");
        let mut inp = Input::new(&z, true);
        assert_eq!(inp.upto(2000, "x").unwrap().len(), 1000);
    }

    #[test]
    fn gzip_bomb_is_inflated_only_to_the_declared_size() {
        // 64 MiB of zeros compresses to ~64 KiB; asking for 1 KiB must stop right there.
        let mut e = GzEncoder::new(Vec::new(), flate2::Compression::best());
        let zeros = vec![0u8; 1 << 20];
        for _ in 0..64 {
            e.write_all(&zeros).unwrap();
        }
        let z = e.finish().unwrap();
        let mut inp = Input::new(&z, true);
        assert!(inp.upto(1024, "declared").is_err());
        let Some(g) = &inp.gz else { unreachable!() };
        assert!(g.out.len() <= 1024 && g.out.capacity() < (1 << 20));
    }

    #[test]
    fn corrupt_gzip_is_an_error() {
        let mut z = gz(&[7u8; 100]);
        let n = z.len();
        z[n - 6] ^= 0xff; // CRC
        let mut inp = Input::new(&z, true);
        assert!(inp.upto(100, "x").unwrap_err().contains("corrupt gzip"));
        let mut inp = Input::new(&z[..n / 2], true);
        assert!(inp.upto(100, "x").is_err());
    }
}
