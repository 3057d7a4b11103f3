//! Plain CDR (XCDR version 1, the encoding of ROS 2's DDS middlewares) for the few message
//! types of the bridges, written by hand as `xrudder::sim::mcap_log` does.
//!
//! The body of a sample follows the 4-byte encapsulation header (which RustDDS writes and
//! reads): each primitive is aligned to its own size (an 8-byte `float64` to 8) counted
//! from the start of the body; a string is a `uint32` length that counts its terminating
//! NUL, the bytes and the NUL; a sequence is a `uint32` element count and the elements
//! (OMG DDS-XTypes 1.3, section 7.4.1 and 7.4.3.5, XCDR1). The reader checks every length
//! against what is left, so a truncated or garbled sample is an error, never a panic or a
//! large allocation.

/// Why a sample does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The sample ends inside a field.
    #[error("truncated at byte {0}")]
    Truncated(usize),
    /// A string without its NUL, or not UTF-8.
    #[error("bad string at byte {0}")]
    BadString(usize),
    /// A sequence or string length beyond what is left of the sample.
    #[error("length {len} at byte {at} exceeds the sample")]
    Length {
        /// The length read.
        len: u32,
        /// Where it was read.
        at: usize,
    },
    /// A field has a value the bridge does not take (e.g. a wrong array length).
    #[error("{0}")]
    Value(String),
    /// Bytes left after the message (beyond the up to 3 bytes of padding allowed).
    #[error("{0} bytes after the message")]
    Trailing(usize),
    /// The encapsulation is not plain CDR.
    #[error("encapsulation {0:02x?} is not CDR_LE or CDR_BE")]
    Encapsulation([u8; 2]),
}

/// Writes a CDR body, little-endian.
#[derive(Debug, Default, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// An empty body.
    pub fn new() -> Self {
        Writer::default()
    }

    fn align(&mut self, n: usize) {
        while !self.buf.len().is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `string`.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// A `sequence<float64>`.
    pub fn seq_f64(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        for &x in v {
            self.f64(x);
        }
    }

    /// A `sequence<string>`.
    pub fn seq_string(&mut self, v: &[&str]) {
        self.u32(v.len() as u32);
        for s in v {
            self.string(s);
        }
    }

    /// The body.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads a CDR body of either byte order.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Reader<'a> {
    /// A reader of `buf`, little-endian if `little`.
    pub fn new(buf: &'a [u8], little: bool) -> Self {
        Reader {
            buf,
            pos: 0,
            little,
        }
    }

    /// A reader for the encapsulation identifier `rep` (`00 01` CDR_LE, `00 00` CDR_BE).
    pub fn for_encapsulation(buf: &'a [u8], rep: [u8; 2]) -> Result<Self, CdrError> {
        match rep {
            [0, 1] => Ok(Reader::new(buf, true)),
            [0, 0] => Ok(Reader::new(buf, false)),
            other => Err(CdrError::Encapsulation(other)),
        }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let pad = (N - self.pos % N) % N;
        let start = self.pos + pad;
        let end = start + N;
        if end > self.buf.len() {
            return Err(CdrError::Truncated(self.pos));
        }
        self.pos = end;
        let mut a = [0u8; N];
        a.copy_from_slice(&self.buf[start..end]);
        Ok(a)
    }

    /// A `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        let b = self.take::<4>()?;
        Ok(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    /// An `int32`.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(self.u32()? as i32)
    }

    /// A `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        let b = self.take::<8>()?;
        Ok(if self.little {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }

    fn count(&mut self, elem: usize) -> Result<usize, CdrError> {
        let at = self.pos;
        let len = self.u32()?;
        if (len as usize).saturating_mul(elem) > self.buf.len() - self.pos {
            return Err(CdrError::Length { len, at });
        }
        Ok(len as usize)
    }

    /// A `string`.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let at = self.pos;
        let n = self.count(1)?;
        if n == 0 {
            return Err(CdrError::BadString(at));
        }
        let bytes = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        if bytes[n - 1] != 0 {
            return Err(CdrError::BadString(at));
        }
        String::from_utf8(bytes[..n - 1].to_vec()).map_err(|_| CdrError::BadString(at))
    }

    /// A `sequence<float64>`.
    pub fn seq_f64(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// A `sequence<string>`.
    pub fn seq_string(&mut self) -> Result<Vec<String>, CdrError> {
        let n = self.count(4)?;
        (0..n).map(|_| self.string()).collect()
    }

    /// The end of the message: at most 3 bytes of padding may follow.
    pub fn end(&self) -> Result<(), CdrError> {
        let left = self.buf.len() - self.pos;
        if left > 3 {
            return Err(CdrError::Trailing(left));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_and_round_trip() {
        let mut w = Writer::new();
        w.i32(-3);
        w.string("ab");
        w.f64(1.5);
        w.seq_string(&["x"]);
        w.seq_f64(&[2.0, -0.25]);
        let b = w.finish();
        // i32 (4) + len (4) + "ab\0" (3) + pad to 16 (5) + f64 (8) = 24; seq len 4 + len 4
        // + "x\0" (2) = 34, pad to 36, count 4 = 40, two f64 = 56.
        assert_eq!(b.len(), 56);
        assert_eq!(&b[8..11], b"ab\0");
        assert_eq!(&b[16..24], &1.5f64.to_le_bytes());
        let mut r = Reader::new(&b, true);
        assert_eq!(r.i32().unwrap(), -3);
        assert_eq!(r.string().unwrap(), "ab");
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.seq_string().unwrap(), vec!["x".to_string()]);
        assert_eq!(r.seq_f64().unwrap(), vec![2.0, -0.25]);
        r.end().unwrap();
    }

    #[test]
    fn bad_input_is_an_error() {
        // A sequence count far beyond the sample: refused before any allocation.
        let mut r = Reader::new(&[0xff, 0xff, 0xff, 0x7f, 0, 0, 0, 0], true);
        assert!(matches!(r.seq_f64(), Err(CdrError::Length { .. })));
        // A string without its NUL.
        let mut r = Reader::new(&[2, 0, 0, 0, b'a', b'b'], true);
        assert_eq!(r.string(), Err(CdrError::BadString(0)));
        // Truncated double.
        let mut r = Reader::new(&[0; 7], true);
        assert_eq!(r.f64(), Err(CdrError::Truncated(0)));
        // Big-endian.
        let mut r = Reader::new(&[0x3f, 0xf8, 0, 0, 0, 0, 0, 0], false);
        assert_eq!(r.f64().unwrap(), 1.5);
        assert!(Reader::for_encapsulation(&[], [0, 7]).is_err());
    }
}
