//! Reading the packaged archives in the tests, and stand-in binaries of
//! other platforms: shared by the packaging tests of both FMI versions and
//! the documentation test.
#![allow(dead_code)]

use std::io::Read;

/// The bytes of the entry `name` of an FMU (the test fails if it is
/// missing).
pub fn entry(archive: &mut zip::ZipArchive<std::fs::File>, name: &str) -> Vec<u8> {
    let mut f = archive
        .by_name(name)
        .unwrap_or_else(|_| panic!("{name} missing from the archive"));
    let mut data = Vec::new();
    f.read_to_end(&mut data).unwrap();
    data
}

/// A minimal PE header of a DLL for `machine` (MZ, e_lfanew = 0x40, "PE\0\0").
pub fn fake_pe(machine: u16) -> Vec<u8> {
    let mut b = vec![0u8; 0x80];
    b[..2].copy_from_slice(b"MZ");
    b[0x3c..0x40].copy_from_slice(&0x40u32.to_le_bytes());
    b[0x40..0x44].copy_from_slice(b"PE\0\0");
    b[0x44..0x46].copy_from_slice(&machine.to_le_bytes());
    b
}
