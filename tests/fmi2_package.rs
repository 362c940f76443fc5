//! Packaging: the archive's entries, the model description and the baked
//! configuration agreeing, the documentation listing every variable.
//! `real_fmu_exports_every_function` (ignored by default: it builds the
//! release library) packages the real FMU and checks with dlopen/dlsym
//! that its binary exports every FMI 2.0 function, unprefixed:
//! `cargo test --test fmi2_package -- --ignored`.

use std::io::Read;

use trms::config::Config;
use trms::package::{documentation, package, package_with_library, DEFAULT_OUT};
use trms::variables::model_description::{guid, model_description_xml};
use trms::variables::table;

fn entry(archive: &mut zip::ZipArchive<std::fs::File>, name: &str) -> Vec<u8> {
    let mut f = archive
        .by_name(name)
        .unwrap_or_else(|_| panic!("{name} missing"));
    let mut data = Vec::new();
    f.read_to_end(&mut data).unwrap();
    data
}

#[test]
fn archive_holds_description_binary_config_and_documentation() {
    let dir = std::env::temp_dir().join(format!("trms-package-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fake = dir.join("libfake.so");
    std::fs::write(&fake, b"not really a library").unwrap();
    let config = Config::parse(
        "[parameters]\nRam = 7.5\n[effects]\nrotor_drag = false\n",
        "test",
    )
    .unwrap();
    let out = package_with_library(&config, &fake, &dir.join("sub/TRMS.fmu")).unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let xml = String::from_utf8(entry(&mut archive, "modelDescription.xml")).unwrap();
    assert_eq!(xml, model_description_xml(&config).unwrap());
    assert!(
        xml.contains(&guid()),
        "the GUID does not depend on start values"
    );
    assert!(xml.contains("name=\"Ram\""));
    assert!(xml.contains("start=\"7.5\""));
    assert_eq!(
        entry(&mut archive, "binaries/linux64/TRMS.so"),
        b"not really a library"
    );
    let toml = String::from_utf8(entry(&mut archive, "resources/config.toml")).unwrap();
    assert_eq!(Config::parse(&toml, "baked").unwrap(), config);
    let html = String::from_utf8(entry(&mut archive, "documentation/index.html")).unwrap();
    assert_eq!(html, documentation(&config));
    assert!(!html.contains("{{"), "every placeholder filled");
    for v in table() {
        assert!(
            html.contains(&format!("<code>{}</code>", v.name)),
            "{} undocumented",
            v.name
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
#[ignore = "builds the release library"]
fn real_fmu_exports_every_function() {
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_OUT);
    let fmu = package(&Config::default(), &out).unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    let binary = entry(&mut archive, "binaries/linux64/TRMS.so");
    let so = std::env::temp_dir().join(format!("TRMS-{}.so", std::process::id()));
    std::fs::write(&so, binary).unwrap();
    let path = std::ffi::CString::new(so.to_str().unwrap()).unwrap();
    // SAFETY: loading our own library; its initializers do nothing.
    let handle = unsafe { libc::dlopen(path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
    assert!(!handle.is_null(), "dlopen failed");
    let names = [
        "fmi2GetTypesPlatform",
        "fmi2GetVersion",
        "fmi2SetDebugLogging",
        "fmi2Instantiate",
        "fmi2FreeInstance",
        "fmi2SetupExperiment",
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2Reset",
        "fmi2GetReal",
        "fmi2GetInteger",
        "fmi2GetBoolean",
        "fmi2GetString",
        "fmi2SetReal",
        "fmi2SetInteger",
        "fmi2SetBoolean",
        "fmi2SetString",
        "fmi2GetFMUstate",
        "fmi2SetFMUstate",
        "fmi2FreeFMUstate",
        "fmi2SerializedFMUstateSize",
        "fmi2SerializeFMUstate",
        "fmi2DeSerializeFMUstate",
        "fmi2GetDirectionalDerivative",
        "fmi2SetRealInputDerivatives",
        "fmi2GetRealOutputDerivatives",
        "fmi2DoStep",
        "fmi2CancelStep",
        "fmi2GetStatus",
        "fmi2GetRealStatus",
        "fmi2GetIntegerStatus",
        "fmi2GetBooleanStatus",
        "fmi2GetStringStatus",
        "fmi2EnterEventMode",
        "fmi2NewDiscreteStates",
        "fmi2EnterContinuousTimeMode",
        "fmi2CompletedIntegratorStep",
        "fmi2SetTime",
        "fmi2SetContinuousStates",
        "fmi2GetDerivatives",
        "fmi2GetEventIndicators",
        "fmi2GetContinuousStates",
        "fmi2GetNominalsOfContinuousStates",
    ];
    assert_eq!(names.len(), 25 + 9 + 10);
    for name in names {
        let c = std::ffi::CString::new(name).unwrap();
        // SAFETY: a valid handle and name.
        assert!(
            !unsafe { libc::dlsym(handle, c.as_ptr()) }.is_null(),
            "{name} not exported"
        );
    }
    // SAFETY: the handle from dlopen, nothing of it in use.
    unsafe { libc::dlclose(handle) };
    std::fs::remove_file(&so).unwrap();
    eprintln!(
        "{}: {} bytes",
        fmu.display(),
        std::fs::metadata(&fmu).unwrap().len()
    );
}
