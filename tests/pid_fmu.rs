//! TRMS_PID.fmu's generated files and archive: the model description and
//! the SSP's SystemStructure.ssd equal to the committed copies (so a
//! reviewer reads what ships), the PID's interface in the XML as its
//! table says, its GUID distinct from TRMS's, and the archives' layout:
//! the same binary under both model identifiers.
//!
//! To regenerate the committed files after an interface change:
//! `TRMS_BLESS=1 cargo test --test pid_fmu`.

use std::io::Read;

mod committed;

use committed::assert_committed;
use trms::fmi2::pid::variables::{guid, model_description_xml, table, MODEL_IDENTIFIER};
use trms_package::{host_platform, package_pid_with_binaries};

fn committed(name: &str, text: &str) {
    assert_committed(
        &format!("modelDescription/{name}"),
        text,
        "TRMS_BLESS=1 cargo test --test pid_fmu",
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
            "documentation/licenses/LICENSE-APACHE.txt".to_string(),
            "documentation/licenses/LICENSE-MIT.txt".to_string(),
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

/// The SSD's system ends with OpenModelica's vendor annotation, the form
/// OMSimulator needs to know the system is a weakly coupled
/// co-simulation: `ssd:Annotations` as the last child of `ssd:System`,
/// holding `ssc:Annotation type="org.openmodelica"` with a fixed-step
/// master at the default experiment's step (0.01 s), its prefix `oms`
/// bound to OMSimulator's schema namespace. Read with an XML parser,
/// element by element, not by matching the generator's text.
#[test]
fn the_ssd_system_ends_with_the_openmodelica_annotation() {
    use quick_xml::events::Event;
    let ssd = trms_package::ssp::system_structure().unwrap();
    let mut reader = quick_xml::Reader::from_str(&ssd);
    let mut path: Vec<String> = Vec::new();
    let mut system_children = Vec::new();
    let mut oms_namespace = None;
    let mut master = None;
    let mut annotation_type = None;
    loop {
        let event = reader.read_event().unwrap();
        let (start, is_empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            Event::End(_) => {
                path.pop();
                (None, false)
            }
            Event::Eof => break,
            _ => (None, false),
        };
        let Some(e) = start else { continue };
        let name = String::from_utf8(e.name().as_ref().to_vec()).unwrap();
        let attr = |key: &str| {
            e.attributes()
                .map(Result::unwrap)
                .find(|a| a.key.as_ref() == key.as_bytes())
                .map(|a| a.unescape_value().unwrap().into_owned())
        };
        if name == "ssd:SystemStructureDescription" {
            oms_namespace = attr("xmlns:oms");
        }
        if path.last().map(String::as_str) == Some("ssd:System") {
            system_children.push(name.clone());
        }
        if name == "ssc:Annotation" {
            annotation_type = attr("type");
        }
        if name == "oms:FixedStepMaster" {
            master = Some((path.clone(), attr("description"), attr("stepSize")));
        }
        if !is_empty {
            path.push(name);
        }
    }
    assert_eq!(
        system_children,
        ["ssd:Elements", "ssd:Connections", "ssd:Annotations"]
    );
    assert_eq!(
        oms_namespace.as_deref(),
        Some("https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd")
    );
    assert_eq!(annotation_type.as_deref(), Some("org.openmodelica"));
    let (at, description, step) = master.expect("no oms:FixedStepMaster");
    assert_eq!(
        at,
        [
            "ssd:SystemStructureDescription",
            "ssd:System",
            "ssd:Annotations",
            "ssc:Annotation",
            "oms:Annotations",
            "oms:SimulationInformation"
        ]
    );
    assert_eq!(description.as_deref(), Some("oms-ma"));
    assert_eq!(step.map(|s| s.parse::<f64>().unwrap()), Some(0.01));
}
