//! The byte form of serialized FMU states, shared by the models: a
//! little-endian [`Writer`] and bounds-checked [`Reader`] of payloads, and
//! the envelope around a payload ([`seal`], [`unseal`]):
//!
//! | field | bytes |
//! | --- | --- |
//! | magic (the model's; its last byte `3` for FMI 3.0) | 8 |
//! | format version (u32) | 4 |
//! | GUID length (u32), GUID (ASCII) | 4 + n |
//! | payload length (u64) | 8 |
//! | payload | the model's |
//! | FNV-1a 64 of every byte before it (u64) | 8 |
//!
//! The checksum is FNV-1a ([`crate::variables::fnv`]): changing any
//! single byte always changes it, so with the exact-length checks a
//! corrupted or truncated string is refused. (It detects accidents, not
//! forgery: FMU states are not a security boundary.)

use super::fmu_state::FmuStateError;
use super::machine::Standard;
use crate::variables::fnv;

/// The magic of a model's states saved through `standard`: the model's
/// own for FMI 2.0 (the bytes FMI 2.0 instances always wrote), its last
/// byte `3` for FMI 3.0, so that each standard's instances refuse the
/// other's states with that reason (their payloads would mean other
/// states of another state machine).
pub fn standard_magic(magic: &[u8; 8], standard: Standard) -> [u8; 8] {
    let mut m = *magic;
    if standard == Standard::Fmi3 {
        m[7] = b'3';
    }
    m
}

/// The standard other than `standard`.
fn other(standard: Standard) -> Standard {
    match standard {
        Standard::Fmi2 => Standard::Fmi3,
        Standard::Fmi3 => Standard::Fmi2,
    }
}

/// The checksum of a serialized state: FNV-1a 64 with the standard basis.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    fnv::fnv1a64(fnv::OFFSET_BASIS, bytes)
}

/// Little-endian writer of a payload.
pub struct Writer(pub Vec<u8>);

impl Writer {
    #[allow(missing_docs)]
    pub fn u8(&mut self, x: u8) {
        self.0.push(x);
    }
    #[allow(missing_docs)]
    pub fn u16(&mut self, x: u16) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    #[allow(missing_docs)]
    pub fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    #[allow(missing_docs)]
    pub fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    #[allow(missing_docs)]
    pub fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    #[allow(missing_docs)]
    pub fn bool(&mut self, b: bool) {
        self.u8(u8::from(b));
    }
}

/// Little-endian reader of a payload, refusing to read past its end.
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Reader<'a> {
        Reader { bytes, at: 0 }
    }

    /// Refuses bytes left over after the last field.
    pub fn finish(&self) -> Result<(), FmuStateError> {
        if self.at != self.bytes.len() {
            return Err(FmuStateError::Length(format!(
                "{} bytes left over",
                self.bytes.len() - self.at
            )));
        }
        Ok(())
    }

    #[allow(missing_docs)]
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], FmuStateError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                FmuStateError::Length(format!(
                    "truncated: {} bytes, more needed at offset {}",
                    self.bytes.len(),
                    self.at
                ))
            })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    #[allow(missing_docs)]
    pub fn array<const N: usize>(&mut self) -> Result<[u8; N], FmuStateError> {
        let mut a = [0; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    #[allow(missing_docs)]
    pub fn u8(&mut self) -> Result<u8, FmuStateError> {
        Ok(self.array::<1>()?[0])
    }
    #[allow(missing_docs)]
    pub fn u16(&mut self) -> Result<u16, FmuStateError> {
        Ok(u16::from_le_bytes(self.array()?))
    }
    #[allow(missing_docs)]
    pub fn u32(&mut self) -> Result<u32, FmuStateError> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    #[allow(missing_docs)]
    pub fn u64(&mut self) -> Result<u64, FmuStateError> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    #[allow(missing_docs)]
    pub fn f64(&mut self) -> Result<f64, FmuStateError> {
        Ok(f64::from_le_bytes(self.array()?))
    }
    #[allow(missing_docs)]
    pub fn bool(&mut self) -> Result<bool, FmuStateError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(FmuStateError::Invalid(format!(
                "boolean byte {b} at offset {}",
                self.at - 1
            ))),
        }
    }
}

/// The envelope around `payload`: magic (of the model, tagged with
/// `standard`), version, GUID, length, checksum.
pub fn seal(
    magic: &[u8; 8],
    standard: Standard,
    version: u32,
    guid: &str,
    payload: &[u8],
) -> Vec<u8> {
    let mut w = Writer(Vec::with_capacity(payload.len() + 64));
    w.0.extend_from_slice(&standard_magic(magic, standard));
    w.u32(version);
    // GUIDs are 38 characters and payloads a few kilobytes at most: the
    // casts cannot truncate.
    w.u32(guid.len() as u32);
    w.0.extend_from_slice(guid.as_bytes());
    w.u64(payload.len() as u64);
    w.0.extend_from_slice(payload);
    let sum = fnv1a64(&w.0);
    w.u64(sum);
    w.0
}

/// The payload inside an envelope, once magic (and the standard it
/// tags), version, GUID, lengths and checksum are checked. A wrong version
/// or GUID is reported as such only when the checksum holds (else the
/// bytes are corrupted).
pub fn unseal<'a>(
    bytes: &'a [u8],
    magic: &[u8; 8],
    standard: Standard,
    version: u32,
    guid: &str,
) -> Result<&'a [u8], FmuStateError> {
    if bytes.len() < 8 {
        return Err(FmuStateError::Length(format!(
            "{} bytes is too short",
            bytes.len()
        )));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    let mut r = Reader::new(body);
    let theirs = r.array::<8>()?;
    if theirs == standard_magic(magic, other(standard)) {
        return Err(FmuStateError::OtherStandard {
            saved: other(standard).name(),
            instance: standard.name(),
        });
    }
    if theirs != standard_magic(magic, standard) {
        return Err(FmuStateError::Magic);
    }
    let sum_ok = fnv1a64(body).to_le_bytes() == sum;
    let theirs = r.u32()?;
    if theirs != version {
        return Err(if sum_ok {
            FmuStateError::Version(theirs)
        } else {
            FmuStateError::Checksum
        });
    }
    let n = r.u32()? as usize;
    let theirs = r.take(n)?;
    if theirs != guid.as_bytes() {
        return Err(if sum_ok {
            FmuStateError::Guid(String::from_utf8_lossy(theirs).into_owned())
        } else {
            FmuStateError::Checksum
        });
    }
    let len = r.u64()?;
    let rest = body.len() - r.at;
    if len != rest as u64 {
        return Err(FmuStateError::Length(format!(
            "the payload should have {len} bytes, {rest} are there"
        )));
    }
    if !sum_ok {
        return Err(FmuStateError::Checksum);
    }
    Ok(&body[r.at..])
}
