//! CDR (XCDR1, little endian) as ROS 2 puts it on the wire: a 4-byte encapsulation header
//! (`00 01 00 00`), then the fields in declaration order, each primitive aligned to its own size
//! counted from the end of the header; strings as a u32 length (terminating NUL included), the
//! bytes and a NUL; sequences as a u32 element count, then the elements; fixed arrays as the
//! elements only.

/// Why a CDR payload could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    #[error("payload ends at byte {at}, {need} more bytes needed")]
    Truncated { at: usize, need: usize },
    #[error("unsupported encapsulation {0:02x?} (expected CDR little endian 00 01)")]
    Encapsulation([u8; 2]),
    #[error("sequence of {len} elements where at most {max} fit")]
    TooLong { len: usize, max: usize },
    #[error("{0}")]
    Invalid(String),
}

/// Appends CDR to a buffer.
#[derive(Debug, Default)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    pub fn new() -> Self {
        let mut w = CdrWriter { buf: Vec::with_capacity(512) };
        w.reset();
        w
    }

    /// Empties the buffer for the next message (keeps its allocation).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    }

    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }

    fn align(&mut self, n: usize) {
        while !(self.buf.len() - 4).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.f64(*x);
        }
    }
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A sequence of int8: count, then the bytes.
    pub fn i8_seq(&mut self, v: &[i8]) {
        self.u32(v.len() as u32);
        self.buf.extend(v.iter().map(|b| *b as u8));
    }
    /// A sequence of f64: count, then the values.
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        self.f64s(v);
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
}

/// Reads CDR from a payload.
#[derive(Debug)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        if buf.len() < 4 {
            return Err(CdrError::Truncated { at: buf.len(), need: 4 - buf.len() });
        }
        if buf[0] != 0x00 || buf[1] != 0x01 {
            return Err(CdrError::Encapsulation([buf[0], buf[1]]));
        }
        Ok(CdrReader { buf, pos: 4 })
    }

    fn take(&mut self, align: usize, n: usize) -> Result<&'a [u8], CdrError> {
        while !(self.pos - 4).is_multiple_of(align) {
            self.pos += 1;
        }
        if self.pos + n > self.buf.len() {
            return Err(CdrError::Truncated { at: self.buf.len(), need: self.pos + n - self.buf.len() });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    pub fn u32(&mut self) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.take(4, 4)?.try_into().unwrap_or_default()))
    }
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.take(4, 4)?.try_into().unwrap_or_default()))
    }
    pub fn u64(&mut self) -> Result<u64, CdrError> {
        Ok(u64::from_le_bytes(self.take(8, 8)?.try_into().unwrap_or_default()))
    }
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.take(8, 8)?.try_into().unwrap_or_default()))
    }
    pub fn f64s(&mut self, out: &mut [f64]) -> Result<(), CdrError> {
        for x in out {
            *x = self.f64()?;
        }
        Ok(())
    }
    /// A sequence of f64 into `out` (the rest of `out` zeroed); returns its length.
    pub fn f64_seq(&mut self, out: &mut [f64]) -> Result<usize, CdrError> {
        let n = self.u32()? as usize;
        if n > out.len() {
            return Err(CdrError::TooLong { len: n, max: out.len() });
        }
        self.f64s(&mut out[..n])?;
        out[n..].iter_mut().for_each(|x| *x = 0.0);
        Ok(n)
    }
    pub fn string(&mut self) -> Result<String, CdrError> {
        let n = self.u32()? as usize;
        let b = self.take(1, n)?;
        let b = b.strip_suffix(&[0]).unwrap_or(b);
        String::from_utf8(b.to_vec()).map_err(|e| CdrError::Invalid(format!("string is not UTF-8: {e}")))
    }
    /// Bytes left unread (a well-formed message leaves at most alignment padding).
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_encapsulation_header() {
        // Written out by hand from the XCDR1 rules: u32 at 0, pad to 8, f64 at 8; string length
        // 3 ("ab" + NUL) at 16, bytes at 20..23, one pad byte, the u64 at 24.
        let mut w = CdrWriter::new();
        w.u32(7);
        w.f64(1.5);
        w.string("ab");
        w.u64(9);
        let mut expect = vec![0u8, 1, 0, 0];
        expect.extend_from_slice(&7u32.to_le_bytes());
        expect.extend_from_slice(&[0; 4]);
        expect.extend_from_slice(&1.5f64.to_le_bytes());
        expect.extend_from_slice(&3u32.to_le_bytes());
        expect.extend_from_slice(b"ab\0");
        expect.push(0);
        expect.extend_from_slice(&9u64.to_le_bytes());
        assert_eq!(w.bytes(), expect.as_slice());
        let mut r = CdrReader::new(w.bytes()).unwrap();
        assert_eq!(r.u32().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.string().unwrap(), "ab");
        assert_eq!(r.u64().unwrap(), 9);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn bad_payloads_are_errors() {
        assert!(matches!(CdrReader::new(&[0, 1]), Err(CdrError::Truncated { .. })));
        assert!(matches!(CdrReader::new(&[0, 0, 0, 0]), Err(CdrError::Encapsulation(_))));
        let mut w = CdrWriter::new();
        w.f64_seq(&[1.0, 2.0, 3.0]);
        let mut out = [0.0; 2];
        assert_eq!(CdrReader::new(w.bytes()).unwrap().f64_seq(&mut out), Err(CdrError::TooLong { len: 3, max: 2 }));
        let b = &w.bytes()[..w.bytes().len() - 1];
        let mut out = [0.0; 4];
        assert!(matches!(CdrReader::new(b).unwrap().f64_seq(&mut out), Err(CdrError::Truncated { .. })));
    }
}
