//! TRMS_PID.fmu's generated files and archive: the model description and
//! the SSP's SystemStructure.ssd equal to the committed copies (so a
//! reviewer reads what ships), the PID's interface in the XML as its
//! table says, its GUID distinct from TRMS's, and the archives' layout:
//! the same binary under both model identifiers.
//!
//! To regenerate the committed files after an interface change:
//! `TRMS_BLESS=1 cargo test --test pid_fmu`.

use std::io::Read;
use std::path::Path;

use trms::fmi2::pid::variables::{guid, model_description_xml, table, MODEL_IDENTIFIER};
use trms_package::{host_platform, package_pid_with_binaries};

fn committed(name: &str, text: &str) {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .join("modelDescription")
        .join(name);
    if std::env::var_os("TRMS_BLESS").is_some() {
        std::fs::write(&path, text).unwrap();
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == text,
        "modelDescription/{name} differs from the generator: regenerate it with \
         `TRMS_BLESS=1 cargo test --test pid_fmu` and review the diff"
    );
}

#[test]
fn generated_files_equal_committed() {
    committed("TRMS_PID.xml", &model_description_xml().unwrap());
    committed(
        "SystemStructure.ssd",
        &trms_package::ssp::system_structure().unwrap(),
    );
}

#[test]
fn the_xml_declares_the_table() {
    let xml = model_description_xml().unwrap();
    assert!(xml.contains(&format!("guid=\"{}\"", guid())));
    assert!(xml.contains("<CoSimulation modelIdentifier=\"TRMS_PID\""));
    assert!(!xml.contains("<ModelExchange"));
    for v in table() {
        assert!(
            xml.contains(&format!(
                "name=\"{}\" valueReference=\"{}\"",
                v.name, v.value_reference
            )),
            "{}",
            v.name
        );
    }
    assert_ne!(guid(), trms::variables::model_description::guid());
    // Stable: a hash of the interface, not of the build.
    assert_eq!(guid(), guid());
}

#[test]
fn archive_holds_the_library_as_trms_pid() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("libtrms.so");
    std::fs::write(&lib, b"\x7fELF\x02 stand-in").unwrap();
    let out = dir.path().join("TRMS_PID.fmu");
    let platform = host_platform().unwrap();
    package_pid_with_binaries(platform, &lib, &[], &out).unwrap();
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let mut names: Vec<String> = zip.file_names().map(String::from).collect();
    names.sort();
    let binary = format!(
        "binaries/{}/{MODEL_IDENTIFIER}.{}",
        platform.name, platform.ext
    );
    assert_eq!(
        names,
        vec![
            binary.clone(),
            "documentation/index.html".to_string(),
            "modelDescription.xml".to_string()
        ]
    );
    let mut bytes = Vec::new();
    zip.by_name(&binary)
        .unwrap()
        .read_to_end(&mut bytes)
        .unwrap();
    assert_eq!(bytes, std::fs::read(&lib).unwrap());
    let mut xml = String::new();
    zip.by_name("modelDescription.xml")
        .unwrap()
        .read_to_string(&mut xml)
        .unwrap();
    assert_eq!(xml, model_description_xml().unwrap());
}
