//! OMG CDR (plain CDR, "XCDR1"), the encoding of ROS 2 messages in rosbag2.
//!
//! A message starts with a 4-byte encapsulation header: `00 01` little
//! endian or `00 00` big endian, then two option bytes. Every primitive is
//! aligned to its own size, counted from the end of that header. Strings
//! are a `u32` length that includes the terminating NUL, then the bytes;
//! sequences are a `u32` count, then the elements.
//!
//! The reader checks every length against the bytes that remain before it
//! allocates, so a corrupt count fails instead of reserving gigabytes.

/// Bytes of the encapsulation header.
pub const HEADER_LEN: usize = 4;

/// What is wrong with a CDR message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CdrErrorKind {
    /// The message ends before the value is complete.
    #[error("the message ends after {len} bytes, {needed} more are needed")]
    Truncated {
        /// Length of the message.
        len: usize,
        /// Bytes missing.
        needed: usize,
    },
    /// The encapsulation header names another encoding (parameter lists, XCDR2).
    #[error(
        "encapsulation kind 0x{0:04x} is not plain CDR (0x0000 big endian or 0x0001 little endian)"
    )]
    Encapsulation(u16),
    /// A string is not UTF-8.
    #[error("a string is not UTF-8")]
    NotUtf8,
    /// A string or sequence is longer than the rest of the message.
    #[error("a length of {count} elements exceeds the {remaining} bytes left")]
    LengthTooLong {
        /// The length read.
        count: u32,
        /// Bytes left in the message.
        remaining: usize,
    },
}

/// A problem in a CDR message, with its byte offset (from the message's start).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("byte {offset}: {kind}")]
pub struct CdrError {
    /// Offset of the value that could not be read.
    pub offset: usize,
    /// What is wrong.
    pub kind: CdrErrorKind,
}

/// Reads values from one CDR message, in order.
#[derive(Debug)]
pub struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    little_endian: bool,
}

impl<'a> Reader<'a> {
    /// A reader positioned after the encapsulation header of `data`.
    pub fn new(data: &'a [u8]) -> Result<Self, CdrError> {
        let header = data.get(..HEADER_LEN).ok_or_else(|| CdrError {
            offset: 0,
            kind: CdrErrorKind::Truncated {
                len: data.len(),
                needed: HEADER_LEN - data.len(),
            },
        })?;
        let kind = u16::from_be_bytes([header[0], header[1]]);
        let little_endian = match kind {
            0x0000 => false,
            0x0001 => true,
            other => {
                return Err(CdrError {
                    offset: 0,
                    kind: CdrErrorKind::Encapsulation(other),
                })
            }
        };
        Ok(Self {
            data,
            pos: HEADER_LEN,
            little_endian,
        })
    }

    fn error(&self, kind: CdrErrorKind) -> CdrError {
        CdrError {
            offset: self.pos,
            kind,
        }
    }

    fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn align(&mut self, size: usize) -> Result<(), CdrError> {
        let misalignment = (self.pos - HEADER_LEN) % size;
        if misalignment != 0 {
            self.take(size - misalignment)?;
        }
        Ok(())
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        let bytes = self
            .data
            .get(self.pos..self.pos.saturating_add(n))
            .ok_or_else(|| {
                self.error(CdrErrorKind::Truncated {
                    len: self.data.len(),
                    needed: n - self.remaining(),
                })
            })?;
        self.pos += n;
        Ok(bytes)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        self.align(N)?;
        let mut out = [0; N];
        out.copy_from_slice(self.take(N)?);
        if !self.little_endian {
            out.reverse();
        }
        Ok(out)
    }

    /// A `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.array().map(u32::from_le_bytes)
    }

    /// An `int32`.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.array().map(i32::from_le_bytes)
    }

    /// A `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.array().map(f64::from_le_bytes)
    }

    /// A sequence length whose elements take at least `min_size` bytes each,
    /// checked against what remains.
    fn count(&mut self, min_size: usize) -> Result<usize, CdrError> {
        let count = self.u32()?;
        let remaining = self.remaining();
        if (count as usize).saturating_mul(min_size) > remaining {
            return Err(self.error(CdrErrorKind::LengthTooLong { count, remaining }));
        }
        Ok(count as usize)
    }

    /// A `string`.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let len = self.count(1)?;
        let start = self.pos;
        let bytes = self.take(len)?;
        let text = bytes.strip_suffix(&[0]).unwrap_or(bytes);
        std::str::from_utf8(text)
            .map(str::to_owned)
            .map_err(|_| CdrError {
                offset: start,
                kind: CdrErrorKind::NotUtf8,
            })
    }

    /// A `string[]`.
    pub fn strings(&mut self) -> Result<Vec<String>, CdrError> {
        // Each string takes at least its 4-byte length.
        let count = self.count(4)?;
        (0..count).map(|_| self.string()).collect()
    }

    /// A `float64[]`.
    pub fn f64s(&mut self) -> Result<Vec<f64>, CdrError> {
        let count = self.count(8)?;
        (0..count).map(|_| self.f64()).collect()
    }
}

/// Writes one little-endian CDR message.
#[derive(Debug)]
pub struct Writer {
    data: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Self::new()
    }
}

impl Writer {
    /// A message with its little-endian encapsulation header.
    pub fn new() -> Self {
        Self {
            data: vec![0x00, 0x01, 0x00, 0x00],
        }
    }

    fn align(&mut self, size: usize) {
        while (self.data.len() - HEADER_LEN) % size != 0 {
            self.data.push(0);
        }
    }

    /// A `uint32`.
    pub fn u32(&mut self, value: u32) {
        self.align(4);
        self.data.extend_from_slice(&value.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, value: i32) {
        self.align(4);
        self.data.extend_from_slice(&value.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, value: f64) {
        self.align(8);
        self.data.extend_from_slice(&value.to_le_bytes());
    }

    /// A `string`.
    pub fn string(&mut self, value: &str) {
        self.length(value.len() + 1);
        self.data.extend_from_slice(value.as_bytes());
        self.data.push(0);
    }

    /// A `string[]`.
    pub fn strings<S: AsRef<str>>(&mut self, values: &[S]) {
        self.length(values.len());
        for v in values {
            self.string(v.as_ref());
        }
    }

    /// A `float64[]`.
    pub fn f64s(&mut self, values: &[f64]) {
        self.length(values.len());
        for &v in values {
            self.f64(v);
        }
    }

    fn length(&mut self, len: usize) {
        // Messages of this crate hold a few joints; a length beyond u32 is a
        // programming error, not input.
        self.u32(u32::try_from(len).unwrap_or(u32::MAX));
    }

    /// The encoded message.
    pub fn finish(self) -> Vec<u8> {
        self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut w = Writer::new();
        w.i32(7);
        w.f64(1.5);
        let bytes = w.finish();
        // i32 at 4..8, padding 8..12, f64 at 12..20 (offset 8 after the header).
        assert_eq!(bytes.len(), 20);
        assert_eq!(&bytes[4..8], &7i32.to_le_bytes());
        assert_eq!(&bytes[12..20], &1.5f64.to_le_bytes());
        let mut r = Reader::new(&bytes).unwrap();
        assert_eq!(r.i32().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), 1.5);
    }

    #[test]
    fn big_endian_messages_read() {
        let mut bytes = vec![0, 0, 0, 0];
        bytes.extend_from_slice(&3u32.to_be_bytes());
        bytes.extend_from_slice(b"ab\0");
        let mut r = Reader::new(&bytes).unwrap();
        assert_eq!(r.string().unwrap(), "ab");
    }

    #[test]
    fn a_huge_count_fails_before_allocating() {
        let mut bytes = vec![0, 1, 0, 0];
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        let err = Reader::new(&bytes).unwrap().f64s().unwrap_err();
        assert_eq!(
            err.kind,
            CdrErrorKind::LengthTooLong {
                count: u32::MAX,
                remaining: 0
            }
        );
        assert_eq!(err.offset, 8);
    }

    #[test]
    fn other_encapsulations_are_named() {
        let err = Reader::new(&[0, 3, 0, 0]).unwrap_err();
        assert_eq!(err.kind, CdrErrorKind::Encapsulation(3));
        let err = Reader::new(&[0, 1]).unwrap_err();
        assert!(matches!(
            err.kind,
            CdrErrorKind::Truncated { needed: 2, .. }
        ));
    }
}
