//! The protocol-buffers wire format, as much of it as the ONNX files of
//! this crate use: varints, length-delimited fields (bytes, strings,
//! embedded messages), and 32- and 64-bit fixed fields when reading.

use crate::error::PolicyError;

/// Wire type of a varint field.
const VARINT: u8 = 0;
/// Wire type of a 64-bit fixed field.
const FIXED64: u8 = 1;
/// Wire type of a length-delimited field.
const LEN: u8 = 2;
/// Wire type of a 32-bit fixed field.
const FIXED32: u8 = 5;

/// Appends protocol-buffers fields to a byte buffer.
#[derive(Debug, Default)]
pub(crate) struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// The encoded bytes.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.buf.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.buf.push(v as u8);
    }

    fn key(&mut self, field: u32, wire: u8) {
        self.varint((u64::from(field) << 3) | u64::from(wire));
    }

    /// An `int64`/`int32`/enum field (negative values as ten-byte varints).
    pub fn int(&mut self, field: u32, v: i64) {
        self.key(field, VARINT);
        self.varint(v as u64);
    }

    /// A `bytes` field.
    pub fn bytes(&mut self, field: u32, v: &[u8]) {
        self.key(field, LEN);
        self.varint(v.len() as u64);
        self.buf.extend_from_slice(v);
    }

    /// A `string` field.
    pub fn string(&mut self, field: u32, v: &str) {
        self.bytes(field, v.as_bytes());
    }

    /// An embedded message, written by `f` into a writer of its own.
    pub fn message(&mut self, field: u32, f: impl FnOnce(&mut Writer)) {
        let mut inner = Writer::default();
        f(&mut inner);
        self.bytes(field, &inner.buf);
    }
}

/// The value of one field read from the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Value<'a> {
    /// A varint (int32, int64, enum, bool).
    Varint(u64),
    /// A fixed 64-bit value (double, fixed64).
    Fixed64(u64),
    /// A length-delimited value (bytes, string, message, packed repeated).
    Bytes(&'a [u8]),
    /// A fixed 32-bit value (float, fixed32).
    Fixed32(u32),
}

impl<'a> Value<'a> {
    /// The value as an integer (a varint field).
    pub fn int(self, what: &str) -> Result<i64, PolicyError> {
        match self {
            Value::Varint(v) => Ok(v as i64),
            _ => Err(malformed(format!("{what}: expected an integer field"))),
        }
    }

    /// The value as bytes (a length-delimited field).
    pub fn bytes(self, what: &str) -> Result<&'a [u8], PolicyError> {
        match self {
            Value::Bytes(b) => Ok(b),
            _ => Err(malformed(format!(
                "{what}: expected a length-delimited field"
            ))),
        }
    }

    /// The value as a UTF-8 string.
    pub fn string(self, what: &str) -> Result<String, PolicyError> {
        let b = self.bytes(what)?;
        String::from_utf8(b.to_vec()).map_err(|_| malformed(format!("{what}: not UTF-8")))
    }

    /// The value as a `float` (a fixed 32-bit field).
    pub fn float(self, what: &str) -> Result<f32, PolicyError> {
        match self {
            Value::Fixed32(v) => Ok(f32::from_bits(v)),
            _ => Err(malformed(format!("{what}: expected a float field"))),
        }
    }
}

/// A [`PolicyError::Format`] for a malformed ONNX file.
pub(crate) fn malformed(message: String) -> PolicyError {
    PolicyError::Format {
        message: format!("ONNX model: {message}"),
        source: None,
    }
}

/// Reads the fields of one message, in order.
#[derive(Debug, Clone)]
pub(crate) struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader of the message encoded in `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    fn varint(&mut self) -> Result<u64, PolicyError> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let Some(&b) = self.buf.get(self.pos) else {
                return Err(malformed("truncated varint".into()));
            };
            self.pos += 1;
            v |= u64::from(b & 0x7f) << shift;
            if b < 0x80 {
                return Ok(v);
            }
        }
        Err(malformed("varint longer than ten bytes".into()))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], PolicyError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| malformed("field runs past the end of its message".into()))?;
        let out = &self.buf[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    /// The next field (number and value), or `None` at the end.
    ///
    /// # Errors
    /// [`PolicyError::Format`] for a truncated field or an unsupported
    /// wire type (groups).
    pub fn next_field(&mut self) -> Result<Option<(u32, Value<'a>)>, PolicyError> {
        if self.pos >= self.buf.len() {
            return Ok(None);
        }
        let key = self.varint()?;
        let field = u32::try_from(key >> 3).map_err(|_| malformed("field number".into()))?;
        let value = match (key & 7) as u8 {
            VARINT => Value::Varint(self.varint()?),
            FIXED64 => {
                let b = self.take(8)?;
                Value::Fixed64(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
            }
            LEN => {
                let n = usize::try_from(self.varint()?).map_err(|_| malformed("length".into()))?;
                Value::Bytes(self.take(n)?)
            }
            FIXED32 => {
                let b = self.take(4)?;
                Value::Fixed32(u32::from_le_bytes(b.try_into().unwrap_or([0; 4])))
            }
            w => return Err(malformed(format!("unsupported wire type {w}"))),
        };
        Ok(Some((field, value)))
    }

    /// The integers of a repeated integer field, packed or not: `value` is
    /// one occurrence of the field.
    pub fn ints(value: Value<'a>, out: &mut Vec<i64>, what: &str) -> Result<(), PolicyError> {
        match value {
            Value::Varint(v) => out.push(v as i64),
            Value::Bytes(b) => {
                let mut r = Reader::new(b);
                while r.pos < b.len() {
                    out.push(r.varint()? as i64);
                }
            }
            _ => return Err(malformed(format!("{what}: expected integers"))),
        }
        Ok(())
    }
}
