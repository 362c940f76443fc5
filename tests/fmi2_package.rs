//! Packaging: the archive's entries, the model description and the baked
//! configuration agreeing, the documentation listing every variable.
//! `real_fmu_exports_every_function` (ignored by default: it builds the
//! release library) packages the real FMU and checks with dlopen/dlsym
//! that its binary exports every FMI 2.0 function, unprefixed:
//! `cargo test --test fmi2_package -- --ignored`.

mod archive;

use archive::{entry, fake_pe};

use trms::config::Config;
use trms::variables::model_description::{guid, model_description_xml};
use trms::variables::table;
use trms_package::{documentation, package, package_with_library, DEFAULT_OUT};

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
    let out = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(DEFAULT_OUT);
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

#[test]
fn binary_directories_follow_the_build_target() {
    use trms_package::{host_platform, platform_of_target};
    let cases = [
        ("x86_64-unknown-linux-gnu", "linux64", "so", "libtrms.so"),
        ("aarch64-unknown-linux-gnu", "linux64", "so", "libtrms.so"),
        ("i686-unknown-linux-gnu", "linux32", "so", "libtrms.so"),
        ("x86_64-pc-windows-msvc", "win64", "dll", "trms.dll"),
        ("x86_64-pc-windows-gnu", "win64", "dll", "trms.dll"),
        ("i686-pc-windows-msvc", "win32", "dll", "trms.dll"),
        ("aarch64-apple-darwin", "darwin64", "dylib", "libtrms.dylib"),
        ("x86_64-apple-darwin", "darwin64", "dylib", "libtrms.dylib"),
    ];
    for (triple, name, ext, file) in cases {
        let p = platform_of_target(triple).unwrap();
        assert_eq!((p.name, p.ext, p.cargo_file), (name, ext, file), "{triple}");
    }
    assert!(platform_of_target("wasm32-unknown-unknown").is_err());
    assert!(platform_of_target("x86_64-unknown-freebsd").is_err());
    // This machine builds the linux64 binary (the CI and test machines are
    // x86-64 Linux).
    assert_eq!(host_platform().unwrap().name, "linux64");
}

#[test]
fn foreign_binaries_are_merged_into_one_fmu_with_the_same_description() {
    use trms_package::{host_platform, package_with_binaries, AddedBinary};
    let dir = tempfile::tempdir().unwrap();
    let so = dir.path().join("libtrms.so");
    std::fs::write(&so, b"\x7fELF\x02\x01\x01 a linux64 build").unwrap();
    let dll = dir.path().join("trms.dll");
    std::fs::write(&dll, fake_pe(0x8664)).unwrap();
    let dylib = dir.path().join("libtrms.dylib");
    std::fs::write(&dylib, [0xcf, 0xfa, 0xed, 0xfe, 7, 0, 0, 1]).unwrap();
    let added = |spec: &str| spec.parse::<AddedBinary>().unwrap();
    let config = Config::default();
    let out = dir.path().join("TRMS.fmu");
    package_with_binaries(
        &config,
        host_platform().unwrap(),
        &so,
        &[
            added(&format!("win64={}", dll.display())),
            added(&format!("darwin64={}", dylib.display())),
        ],
        &out,
    )
    .unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let mut names: Vec<String> = archive.file_names().map(str::to_string).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "binaries/darwin64/TRMS.dylib",
            "binaries/linux64/TRMS.so",
            "binaries/win64/TRMS.dll",
            "documentation/index.html",
            "documentation/licenses/LICENSE-APACHE.txt",
            "documentation/licenses/LICENSE-MIT.txt",
            "modelDescription.xml",
            "resources/config.toml",
        ]
    );
    assert_eq!(
        entry(&mut archive, "binaries/win64/TRMS.dll"),
        fake_pe(0x8664)
    );
    let xml = String::from_utf8(entry(&mut archive, "modelDescription.xml")).unwrap();
    // The description is the one-platform FMU's, and its modelIdentifier
    // names every binary (section 2.3).
    assert_eq!(xml, model_description_xml(&config).unwrap());
    assert!(xml.contains("modelIdentifier=\"TRMS\""));
}

#[test]
fn a_binary_for_the_wrong_platform_or_twice_is_refused() {
    use trms_package::{host_platform, package_with_binaries, AddedBinary, PackageError};
    let dir = tempfile::tempdir().unwrap();
    let so = dir.path().join("libtrms.so");
    std::fs::write(&so, b"\x7fELF\x02\x01\x01 linux64").unwrap();
    let win32 = dir.path().join("trms32.dll");
    std::fs::write(&win32, fake_pe(0x014c)).unwrap();
    let out = dir.path().join("TRMS.fmu");
    let try_with = |spec: String| {
        package_with_binaries(
            &Config::default(),
            host_platform().unwrap(),
            &so,
            &[spec.parse::<AddedBinary>().unwrap()],
            &out,
        )
    };
    // A Linux library offered as the Windows one, a 32-bit DLL as win64.
    let e = try_with(format!("win64={}", so.display())).unwrap_err();
    assert!(matches!(e, PackageError::WrongBinary { .. }), "{e}");
    assert!(e.to_string().contains("PE (Windows DLL) 64-bit"), "{e}");
    let e = try_with(format!("win64={}", win32.display())).unwrap_err();
    assert!(matches!(e, PackageError::WrongBinary { .. }), "{e}");
    assert!(try_with(format!("win32={}", win32.display())).is_ok());
    let e = try_with(format!("darwin64={}", so.display())).unwrap_err();
    assert!(e.to_string().contains("Mach-O"), "{e}");
    let e = try_with(format!("linux64={}", so.display())).unwrap_err();
    assert!(
        matches!(e, PackageError::DuplicatePlatform("linux64")),
        "{e}"
    );
    assert!("win65=x.dll".parse::<AddedBinary>().is_err());
    assert!("trms.dll".parse::<AddedBinary>().is_err());
}
