//! The ROS 1 serialization (the ROS wiki's "msg" page, "Serialization"): fields in order, little
//! endian, no padding; a string is a `uint32` length and its bytes; a variable-length array a
//! `uint32` count and its elements; `time` two `uint32` (sec, nsec); `bool` one byte.

/// A message that ended early or holds what its type cannot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{ty}: {why}")]
pub struct WireError {
    pub ty: &'static str,
    pub why: String,
}

pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
    ty: &'static str,
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8], ty: &'static str) -> Reader<'a> {
        Reader { buf, at: 0, ty }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        if self.buf.len() - self.at < n {
            return Err(WireError {
                ty: self.ty,
                why: format!("the message ends at byte {} where {n} more were needed", self.buf.len()),
            });
        }
        let s = &self.buf[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    pub fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.take(1)?[0])
    }
    pub fn bool(&mut self) -> Result<bool, WireError> {
        Ok(self.u8()? != 0)
    }
    pub fn u16(&mut self) -> Result<u16, WireError> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().expect("2")))
    }
    pub fn u32(&mut self) -> Result<u32, WireError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }
    pub fn i32(&mut self) -> Result<i32, WireError> {
        Ok(i32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }
    pub fn f64(&mut self) -> Result<f64, WireError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }

    /// An array's count, checked against what is left (`elem` bytes at least per element).
    fn count(&mut self, elem: usize) -> Result<usize, WireError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(elem) > self.buf.len() - self.at {
            return Err(WireError { ty: self.ty, why: format!("an array of {n} does not fit in the message") });
        }
        Ok(n)
    }

    pub fn string(&mut self) -> Result<String, WireError> {
        let n = self.count(1)?;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| WireError { ty: self.ty, why: "a string is not UTF-8".into() })
    }
    pub fn f64s(&mut self) -> Result<Vec<f64>, WireError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn strings(&mut self) -> Result<Vec<String>, WireError> {
        let n = self.count(4)?;
        (0..n).map(|_| self.string()).collect()
    }

    /// The whole message was read (a longer one is of another type).
    pub fn end(&self) -> Result<(), WireError> {
        if self.at != self.buf.len() {
            return Err(WireError {
                ty: self.ty,
                why: format!("{} bytes left over after the last field", self.buf.len() - self.at),
            });
        }
        Ok(())
    }
}

/// Appends ROS 1 serialized fields.
#[derive(Default)]
pub struct Writer {
    pub buf: Vec<u8>,
}

impl Writer {
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    pub fn u16(&mut self, v: u16) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.buf.extend_from_slice(s.as_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        v.iter().for_each(|x| self.f64(*x));
    }
    pub fn strings(&mut self, v: &[String]) {
        self.u32(v.len() as u32);
        v.iter().for_each(|s| self.string(s));
    }
}
