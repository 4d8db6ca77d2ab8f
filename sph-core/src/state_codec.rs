//! The byte encoding of a simulation's state between two steps, for checkpoints: a
//! [`StateWriter`] appends little-endian values and length-prefixed arrays, a
//! [`StateReader`] reads them back in the same order and refuses a short or inconsistent
//! buffer with [`SimError::Checkpoint`] instead of panicking.
//!
//! Values keep their bits (`Real` is written as its own width, so an f32 build's checkpoint
//! is refused by an f64 build through the header the caller writes), which is what makes a
//! resumed run bit-identical to an uninterrupted one.
//!
//! Plugins ([`crate::PressureSolver`], [`crate::TurbulenceModel`]) write the state they keep
//! across steps outside the fluid's registered fields (which the fluid's own state carries)
//! through `save_state` and read it back through `restore_state`.

use crate::error::SimError;
use crate::real::{Real, Vec3};

/// Appends values to a byte buffer (little-endian).
#[derive(Debug, Default)]
pub struct StateWriter {
    bytes: Vec<u8>,
}

impl StateWriter {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    /// The bytes written so far.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }

    /// The number of bytes written so far.
    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    /// Whether nothing was written.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// A `u8`.
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }

    /// A `bool` as one byte.
    pub fn bool(&mut self, v: bool) {
        self.bytes.push(v as u8);
    }

    /// A `u32`.
    pub fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// A `u64`.
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// A `usize`, as a `u64`.
    pub fn usize(&mut self, v: usize) {
        self.u64(v as u64);
    }

    /// An `f64`, bit for bit.
    pub fn f64(&mut self, v: f64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// A [`Real`], bit for bit.
    pub fn real(&mut self, v: Real) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// An optional `u64` (a flag byte, then the value if present).
    pub fn option_u64(&mut self, v: Option<u64>) {
        self.bool(v.is_some());
        if let Some(v) = v {
            self.u64(v);
        }
    }

    /// A length-prefixed byte string.
    pub fn bytes(&mut self, v: &[u8]) {
        self.usize(v.len());
        self.bytes.extend_from_slice(v);
    }

    /// A length-prefixed UTF-8 string.
    pub fn str(&mut self, v: &str) {
        self.bytes(v.as_bytes());
    }

    /// A length-prefixed array of `u32`.
    pub fn u32s(&mut self, v: &[u32]) {
        self.usize(v.len());
        self.bytes.reserve(4 * v.len());
        for x in v {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// A length-prefixed array of [`Real`].
    pub fn reals(&mut self, v: &[Real]) {
        self.usize(v.len());
        self.bytes.reserve(std::mem::size_of_val(v));
        for x in v {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// A length-prefixed array of [`Vec3`].
    pub fn vec3s(&mut self, v: &[Vec3]) {
        self.usize(v.len());
        self.bytes.reserve(std::mem::size_of_val(v));
        for x in v {
            for c in x.iter() {
                self.bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
}

/// Reads values in the order a [`StateWriter`] wrote them.
#[derive(Debug)]
pub struct StateReader<'a> {
    bytes: &'a [u8],
    at: usize,
    what: &'static str,
}

impl<'a> StateReader<'a> {
    /// A reader of `bytes`; `what` names the section in errors (`fluid`, `dfsph`, ...).
    pub fn new(bytes: &'a [u8], what: &'static str) -> Self {
        Self { bytes, at: 0, what }
    }

    fn error(&self, why: impl Into<String>) -> SimError {
        SimError::Checkpoint {
            section: self.what,
            reason: why.into(),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], SimError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| self.error(format!("ends at byte {} of {n} more wanted", self.bytes.len())))?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], SimError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    /// Fails unless every byte was read (a section a plugin did not consume is a mismatch
    /// between the checkpoint and the build that reads it).
    pub fn finish(&self) -> Result<(), SimError> {
        if self.at == self.bytes.len() {
            Ok(())
        } else {
            Err(self.error(format!(
                "{} bytes left unread of {}: written by a different model or version",
                self.bytes.len() - self.at,
                self.bytes.len()
            )))
        }
    }

    /// A `u8`.
    pub fn u8(&mut self) -> Result<u8, SimError> {
        Ok(self.take(1)?[0])
    }

    /// A `bool`.
    pub fn bool(&mut self) -> Result<bool, SimError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(self.error(format!("flag byte {b}, expected 0 or 1"))),
        }
    }

    /// A `u32`.
    pub fn u32(&mut self) -> Result<u32, SimError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    /// A `u64`.
    pub fn u64(&mut self) -> Result<u64, SimError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    /// A `usize` written as a `u64`.
    pub fn usize(&mut self) -> Result<usize, SimError> {
        let v = self.u64()?;
        usize::try_from(v).map_err(|_| self.error(format!("count {v} does not fit this machine")))
    }

    /// An `f64`.
    pub fn f64(&mut self) -> Result<f64, SimError> {
        Ok(f64::from_le_bytes(self.array()?))
    }

    /// A [`Real`].
    pub fn real(&mut self) -> Result<Real, SimError> {
        Ok(Real::from_le_bytes(self.array()?))
    }

    /// An optional `u64`.
    pub fn option_u64(&mut self) -> Result<Option<u64>, SimError> {
        Ok(if self.bool()? { Some(self.u64()?) } else { None })
    }

    /// A length-prefixed byte string.
    pub fn bytes(&mut self) -> Result<&'a [u8], SimError> {
        let n = self.usize()?;
        self.take(n)
    }

    /// A length-prefixed UTF-8 string.
    pub fn string(&mut self) -> Result<String, SimError> {
        let b = self.bytes()?;
        String::from_utf8(b.to_vec()).map_err(|_| self.error("a string that is not UTF-8"))
    }

    /// A length-prefixed count of items of `size` bytes, checked against what is left
    /// before anything is allocated.
    fn count(&mut self, size: usize) -> Result<usize, SimError> {
        let n = self.usize()?;
        if n.checked_mul(size).is_none_or(|b| b > self.bytes.len() - self.at) {
            return Err(self.error(format!("an array of {n} items longer than the file")));
        }
        Ok(n)
    }

    /// A length-prefixed array of `u32`.
    pub fn u32s(&mut self) -> Result<Vec<u32>, SimError> {
        let n = self.count(4)?;
        let b = self.take(4 * n)?;
        Ok(b.chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }

    /// A length-prefixed array of [`Real`].
    pub fn reals(&mut self) -> Result<Vec<Real>, SimError> {
        const S: usize = std::mem::size_of::<Real>();
        let n = self.count(S)?;
        let b = self.take(S * n)?;
        Ok(b.chunks_exact(S).map(real_from).collect())
    }

    /// A length-prefixed array of [`Vec3`].
    pub fn vec3s(&mut self) -> Result<Vec<Vec3>, SimError> {
        const S: usize = std::mem::size_of::<Real>();
        let n = self.count(3 * S)?;
        let b = self.take(3 * S * n)?;
        Ok(b.chunks_exact(3 * S)
            .map(|c| Vec3::new(real_from(&c[..S]), real_from(&c[S..2 * S]), real_from(&c[2 * S..])))
            .collect())
    }
}

fn real_from(c: &[u8]) -> Real {
    let mut a = [0u8; std::mem::size_of::<Real>()];
    a.copy_from_slice(c);
    Real::from_le_bytes(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_read_back_bit_for_bit_in_order() {
        let mut w = StateWriter::new();
        w.u8(7);
        w.bool(true);
        w.u32(0xdead_beef);
        w.u64(u64::MAX);
        w.f64(-0.1);
        w.real(Real::MIN_POSITIVE);
        w.option_u64(None);
        w.option_u64(Some(3));
        w.str("mcvsph");
        w.u32s(&[1, 2, 3]);
        w.reals(&[0.5, -0.0, Real::NAN]);
        w.vec3s(&[Vec3::new(1.0, -2.0, 3.5)]);
        let bytes = w.into_bytes();
        let mut r = StateReader::new(&bytes, "test");
        assert_eq!(r.u8().unwrap(), 7);
        assert!(r.bool().unwrap());
        assert_eq!(r.u32().unwrap(), 0xdead_beef);
        assert_eq!(r.u64().unwrap(), u64::MAX);
        assert_eq!(r.f64().unwrap().to_bits(), (-0.1f64).to_bits());
        assert_eq!(r.real().unwrap(), Real::MIN_POSITIVE);
        assert_eq!(r.option_u64().unwrap(), None);
        assert_eq!(r.option_u64().unwrap(), Some(3));
        assert_eq!(r.string().unwrap(), "mcvsph");
        assert_eq!(r.u32s().unwrap(), [1, 2, 3]);
        let reals = r.reals().unwrap();
        assert_eq!(reals[1].to_bits(), (-0.0 as Real).to_bits());
        assert!(reals[2].is_nan());
        assert_eq!(r.vec3s().unwrap(), [Vec3::new(1.0, -2.0, 3.5)]);
        r.finish().unwrap();
    }

    #[test]
    fn short_inconsistent_or_unread_buffers_are_errors_not_panics() {
        let mut w = StateWriter::new();
        w.vec3s(&[Vec3::zeros(); 4]);
        let bytes = w.into_bytes();
        for cut in 0..bytes.len() {
            let mut r = StateReader::new(&bytes[..cut], "fluid");
            let e = r.vec3s().unwrap_err().to_string();
            assert!(e.contains("fluid"), "{e}");
        }
        // A huge count is refused before allocating.
        let mut w = StateWriter::new();
        w.u64(u64::MAX / 2);
        let bytes = w.into_bytes();
        assert!(StateReader::new(&bytes, "x").reals().is_err());
        let mut r = StateReader::new(&[2u8, 0], "x");
        assert!(r.bool().is_err());
        let r = StateReader::new(&[0u8], "x");
        assert!(r.finish().unwrap_err().to_string().contains("left unread"));
    }
}
