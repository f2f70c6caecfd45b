//! OMG CDR (XCDR1), the serialisation of ROS 2 messages, by hand: enough for the messages
//! urbanscan reads and writes (`sensor_msgs/msg/LaserScan`, `tf2_msgs/msg/TFMessage`,
//! `urbanscan_msgs/msg/ObjectArray`).
//!
//! A message is a 4-byte encapsulation header (`00 01 00 00` little-endian, `00 00 00 00`
//! big-endian) followed by its fields in order. Every primitive is aligned to its own size
//! (at most 8), counted from the end of the header. A string is a `uint32` length that
//! includes a terminating NUL, then the bytes and the NUL; a sequence is a `uint32` element
//! count, then the elements.

/// The encapsulation header of little-endian CDR (`CDR_LE`).
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// The encapsulation header of big-endian CDR (`CDR_BE`).
pub const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Writes a little-endian CDR message.
#[derive(Clone, Debug)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        CdrWriter::new()
    }
}

impl CdrWriter {
    /// A message holding only its encapsulation header.
    pub fn new() -> CdrWriter {
        CdrWriter::with_capacity(64)
    }

    /// Like [`CdrWriter::new`], with room for `capacity` bytes.
    pub fn with_capacity(capacity: usize) -> CdrWriter {
        let mut buf = Vec::with_capacity(capacity.max(4));
        buf.extend_from_slice(&CDR_LE);
        CdrWriter { buf }
    }

    fn align(&mut self, size: usize) {
        let offset = self.buf.len() - CDR_LE.len();
        let pad = (size - offset % size) % size;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// A `uint8`.
    pub fn u8(&mut self, value: u8) {
        self.buf.push(value);
    }

    /// A `bool` (one byte, 0 or 1).
    pub fn bool(&mut self, value: bool) {
        self.buf.push(u8::from(value));
    }

    /// A `uint32`.
    pub fn u32(&mut self, value: u32) {
        self.align(4);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, value: i32) {
        self.align(4);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// A `float32`.
    pub fn f32(&mut self, value: f32) {
        self.align(4);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, value: f64) {
        self.align(8);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// A sequence length (or the length of anything counted by a `uint32`). Lengths beyond
    /// `u32::MAX` cannot be written in CDR; they are saturated (never reached by urbanscan).
    pub fn len(&mut self, len: usize) {
        self.u32(u32::try_from(len).unwrap_or(u32::MAX));
    }

    /// A `string`.
    pub fn string(&mut self, value: &str) {
        self.len(value.len() + 1);
        self.buf.extend_from_slice(value.as_bytes());
        self.buf.push(0);
    }

    /// A `float32[]` (unbounded sequence).
    pub fn f32_seq(&mut self, values: &[f32]) {
        self.len(values.len());
        self.buf.reserve(4 * values.len());
        for v in values {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// The message, header included.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// The message so far, header included.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf
    }
}

/// Reads a CDR message (either byte order); every error says what was being read.
#[derive(Clone, Debug)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
    little_endian: bool,
}

/// A CDR message that cannot be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The message is shorter than its encapsulation header.
    #[error("message of {len} bytes has no CDR encapsulation header")]
    NoHeader {
        /// Message length.
        len: usize,
    },
    /// The encapsulation is not plain CDR.
    #[error("unsupported CDR encapsulation {header:02x?} (expected 00 01 or 00 00)")]
    Encapsulation {
        /// The first two bytes.
        header: [u8; 2],
    },
    /// The message ends inside a field.
    #[error("message ends at byte {len} while reading {what} at byte {at}")]
    Truncated {
        /// The field being read.
        what: &'static str,
        /// Its offset in the message.
        at: usize,
        /// Message length.
        len: usize,
    },
    /// A string is not NUL-terminated UTF-8.
    #[error("string at byte {at} is not NUL-terminated UTF-8")]
    BadString {
        /// Its offset in the message.
        at: usize,
    },
}

impl<'a> CdrReader<'a> {
    /// Reads the encapsulation header of `data`.
    pub fn new(data: &'a [u8]) -> Result<CdrReader<'a>, CdrError> {
        let header = data
            .get(..4)
            .ok_or(CdrError::NoHeader { len: data.len() })?;
        let little_endian = match header {
            [0x00, 0x01, _, _] => true,
            [0x00, 0x00, _, _] => false,
            [a, b, _, _] => return Err(CdrError::Encapsulation { header: [*a, *b] }),
            _ => return Err(CdrError::NoHeader { len: data.len() }),
        };
        Ok(CdrReader {
            data,
            pos: 4,
            little_endian,
        })
    }

    fn take<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], CdrError> {
        let align = N.min(8);
        let offset = self.pos - 4;
        let start = self.pos + (align - offset % align) % align;
        let truncated = CdrError::Truncated {
            what,
            at: start,
            len: self.data.len(),
        };
        let bytes = self
            .data
            .get(start..start + N)
            .ok_or(truncated)?
            .try_into()
            .map_err(|_| CdrError::Truncated {
                what,
                at: start,
                len: self.data.len(),
            })?;
        self.pos = start + N;
        Ok(bytes)
    }

    /// A `uint8`.
    pub fn u8(&mut self, what: &'static str) -> Result<u8, CdrError> {
        Ok(self.take::<1>(what)?[0])
    }

    /// A `bool`.
    pub fn bool(&mut self, what: &'static str) -> Result<bool, CdrError> {
        Ok(self.u8(what)? != 0)
    }

    /// A `uint32`.
    pub fn u32(&mut self, what: &'static str) -> Result<u32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little_endian {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    /// An `int32`.
    pub fn i32(&mut self, what: &'static str) -> Result<i32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little_endian {
            i32::from_le_bytes(b)
        } else {
            i32::from_be_bytes(b)
        })
    }

    /// A `float32`.
    pub fn f32(&mut self, what: &'static str) -> Result<f32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little_endian {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        })
    }

    /// A `float64`.
    pub fn f64(&mut self, what: &'static str) -> Result<f64, CdrError> {
        let b = self.take::<8>(what)?;
        Ok(if self.little_endian {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }

    /// A `string`.
    pub fn string(&mut self, what: &'static str) -> Result<String, CdrError> {
        let len = self.u32(what)? as usize;
        let at = self.pos;
        let bytes = self
            .data
            .get(at..at.saturating_add(len))
            .ok_or(CdrError::Truncated {
                what,
                at,
                len: self.data.len(),
            })?;
        self.pos = at + len;
        match bytes.split_last() {
            // An empty string may be written with length 0 by some writers.
            None => Ok(String::new()),
            Some((0, text)) => std::str::from_utf8(text)
                .map(str::to_owned)
                .map_err(|_| CdrError::BadString { at }),
            Some(_) => Err(CdrError::BadString { at }),
        }
    }

    /// A `float32[]`.
    pub fn f32_seq(&mut self, what: &'static str) -> Result<Vec<f32>, CdrError> {
        let count = self.u32(what)? as usize;
        let at = self.pos;
        let bytes = self
            .data
            .get(at..at.saturating_add(count.saturating_mul(4)))
            .ok_or(CdrError::Truncated {
                what,
                at,
                len: self.data.len(),
            })?;
        self.pos = at + bytes.len();
        Ok(bytes
            .chunks_exact(4)
            .map(|c| {
                let b = [c[0], c[1], c[2], c[3]];
                if self.little_endian {
                    f32::from_le_bytes(b)
                } else {
                    f32::from_be_bytes(b)
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_the_end_of_the_header() {
        let mut w = CdrWriter::new();
        w.u8(7);
        w.u32(1);
        w.string("ab");
        w.f64(0.5);
        let bytes = w.into_bytes();
        let expected: Vec<u8> = [
            &CDR_LE[..],
            &[7, 0, 0, 0],         // u8 at 0, padding to 4
            &1u32.to_le_bytes(),   // u32 at 4
            &3u32.to_le_bytes(),   // string length (with the NUL) at 8
            b"ab\0",               // at 12..15
            &[0],                  // padding to 16
            &0.5f64.to_le_bytes(), // f64 at 16
        ]
        .concat();
        assert_eq!(bytes, expected);
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.u32("b").unwrap(), 1);
        assert_eq!(r.string("c").unwrap(), "ab");
        assert_eq!(r.f64("d").unwrap(), 0.5);
        assert!(matches!(r.u8("e"), Err(CdrError::Truncated { .. })));
    }

    #[test]
    fn sequences_and_big_endian() {
        let mut w = CdrWriter::new();
        w.i32(-3);
        w.f32_seq(&[1.0, f32::INFINITY]);
        w.f32_seq(&[]);
        let bytes = w.into_bytes();
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.i32("i").unwrap(), -3);
        assert_eq!(r.f32_seq("s").unwrap(), vec![1.0, f32::INFINITY]);
        assert!(r.f32_seq("t").unwrap().is_empty());

        let be = [0, 0, 0, 0, 0, 0, 0, 2, 0x3f, 0x80, 0, 0];
        let mut r = CdrReader::new(&be).unwrap();
        assert_eq!(r.u32("n").unwrap(), 2);
        assert_eq!(r.f32("x").unwrap(), 1.0);
    }

    #[test]
    fn malformed_messages_are_errors() {
        assert_eq!(
            CdrReader::new(&[0, 1]).unwrap_err(),
            CdrError::NoHeader { len: 2 }
        );
        assert!(matches!(
            CdrReader::new(&[0, 7, 0, 0]),
            Err(CdrError::Encapsulation { .. })
        ));
        let mut w = CdrWriter::new();
        w.u32(1000);
        let bytes = w.into_bytes();
        assert!(matches!(
            CdrReader::new(&bytes).unwrap().f32_seq("ranges"),
            Err(CdrError::Truncated { what: "ranges", .. })
        ));
        let bad = [0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b'];
        assert!(matches!(
            CdrReader::new(&bad).unwrap().string("frame_id"),
            Err(CdrError::BadString { .. })
        ));
    }
}
