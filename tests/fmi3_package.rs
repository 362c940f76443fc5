//! Packaging of the FMI 3.0 FMU: the archive's entries (the FMI 3.0
//! description, the binary in its platform-tuple directory of FMI 3.0
//! section 2.5.1, the configuration, the documentation and the licences),
//! binaries built elsewhere placed by the processor their header names,
//! and the name beside TRMS.fmu.
//! `real_fmu_exports_every_fmi3_function` (ignored by default: it builds
//! the release library) packages the real FMU and checks with dlopen/dlsym
//! that its binary exports every function FMI 3.0 asks of a Co-Simulation
//! and Model Exchange FMU: `cargo test --test fmi3_package -- --ignored`.

mod archive;

use std::path::Path;

use archive::{entry, fake_pe};

use trms::config::Config;
use trms::variables::model_description::guid;
use trms::variables::model_description_fmi3::model_description_fmi3_xml;
use trms::variables::table;
use trms_package::{
    arch_of_target, archs_of_binary, documentation, documentation_fmi3, fmi3_path, host_platform,
    package_fmi3_for, package_fmi3_with_binaries, platform_named, AddedBinary, PackageError,
    DEFAULT_FMI3_OUT, DEFAULT_OUT,
};

fn names(archive: &zip::ZipArchive<std::fs::File>) -> Vec<String> {
    let mut names: Vec<String> = archive.file_names().map(str::to_string).collect();
    names.sort();
    names
}

/// An ELF header of a 64-bit little-endian shared object for `machine`
/// (e_machine at offset 18).
fn fake_elf(machine: u16) -> Vec<u8> {
    let mut b = vec![0u8; 64];
    b[..4].copy_from_slice(b"\x7fELF");
    b[4] = 2; // 64-bit
    b[5] = 1; // little-endian
    b[18..20].copy_from_slice(&machine.to_le_bytes());
    b
}

/// A universal Mach-O header (big-endian) with one slice per CPU type.
fn fake_universal(cpus: &[u32]) -> Vec<u8> {
    let mut b = vec![0xca, 0xfe, 0xba, 0xbe];
    b.extend((cpus.len() as u32).to_be_bytes());
    for cpu in cpus {
        b.extend(cpu.to_be_bytes()); // cputype
        b.extend([0u8; 16]); // subtype, offset, size, align
    }
    b
}

#[test]
fn archive_holds_the_fmi3_description_binary_config_and_documentation() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("libfake.so");
    std::fs::write(&fake, b"not really a library").unwrap();
    let config = Config::parse(
        "[parameters]\nRam = 7.5\n[effects]\nrotor_drag = false\n",
        "test",
    )
    .unwrap();
    let out = dir.path().join("sub/TRMS-fmi3.fmu");
    package_fmi3_with_binaries(
        &config,
        host_platform().unwrap(),
        "x86_64",
        &fake,
        &[],
        &out,
    )
    .unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    assert_eq!(
        names(&archive),
        [
            "binaries/x86_64-linux/TRMS.so",
            "documentation/index.html",
            "documentation/licenses/LICENSE-APACHE.txt",
            "documentation/licenses/LICENSE-MIT.txt",
            "modelDescription.xml",
            "resources/config.toml",
        ]
    );
    let xml = String::from_utf8(entry(&mut archive, "modelDescription.xml")).unwrap();
    assert_eq!(xml, model_description_fmi3_xml(&config).unwrap());
    assert!(xml.contains("fmiVersion=\"3.0\""));
    assert!(
        xml.contains(&format!("instantiationToken=\"{}\"", guid())),
        "the token does not depend on start values"
    );
    assert!(xml.contains("name=\"Ram\""));
    assert!(xml.contains("start=\"7.5\""));
    assert_eq!(
        entry(&mut archive, "binaries/x86_64-linux/TRMS.so"),
        b"not really a library"
    );
    let toml = String::from_utf8(entry(&mut archive, "resources/config.toml")).unwrap();
    assert_eq!(Config::parse(&toml, "baked").unwrap(), config);
    let html = String::from_utf8(entry(&mut archive, "documentation/index.html")).unwrap();
    assert_eq!(html, documentation_fmi3(&config));
    assert!(!html.contains("{{"), "every placeholder filled");
    assert!(html.contains("<title>TRMS: twin-rotor MIMO system, FMI 3.0 Co-Simulation"));
    assert!(html.contains("This archive: FMI 3.0"));
    assert!(html.contains("structuralParameter"));
    for v in table() {
        assert!(
            html.contains(&format!("<code>{}</code>", v.name)),
            "{} undocumented",
            v.name
        );
    }
    // The FMI 2.0 page says nothing of FMI 3.0.
    let html2 = documentation(&config);
    assert!(!html2.contains("FMI 3.0") && !html2.contains("fmi3"));
    assert!(html2.contains("<title>TRMS: twin-rotor MIMO system, FMI 2.0 Co-Simulation"));
}

#[test]
fn the_fmi3_fmu_is_written_beside_the_fmi2_one() {
    assert_eq!(
        fmi3_path(Path::new(DEFAULT_OUT)),
        Path::new(DEFAULT_FMI3_OUT)
    );
    assert_eq!(
        fmi3_path(Path::new("/tmp/x/Plant.fmu")),
        Path::new("/tmp/x/Plant-fmi3.fmu")
    );
}

#[test]
fn platform_tuples_follow_the_processor() {
    // Rust target triples -> the <arch> of FMI 3.0 section 2.5.1.
    let cases = [
        ("x86_64-unknown-linux-gnu", "x86_64"),
        ("aarch64-unknown-linux-gnu", "aarch64"),
        ("i686-pc-windows-msvc", "x86"),
        ("x86_64-pc-windows-gnu", "x86_64"),
        ("aarch64-apple-darwin", "aarch64"),
        ("armv7-unknown-linux-gnueabihf", "aarch32"),
    ];
    for (triple, arch) in cases {
        assert_eq!(arch_of_target(triple).unwrap(), arch, "{triple}");
    }
    let e = arch_of_target("s390x-unknown-linux-gnu").unwrap_err();
    assert!(matches!(e, PackageError::Architecture(_)), "{e}");
    // Headers: ELF e_machine, PE machine, Mach-O CPU types (x86-64 and
    // ARM64 are 7 and 12 with the 64-bit flag 0x01000000).
    assert_eq!(archs_of_binary(&fake_elf(0x3e)), ["x86_64"]);
    assert_eq!(archs_of_binary(&fake_elf(0xb7)), ["aarch64"]);
    assert_eq!(archs_of_binary(&fake_pe(0x8664)), ["x86_64"]);
    assert_eq!(archs_of_binary(&fake_pe(0x014c)), ["x86"]);
    assert_eq!(
        archs_of_binary(&fake_universal(&[0x0100_0007, 0x0100_000c])),
        ["x86_64", "aarch64"]
    );
    let mut thin = vec![0xcf, 0xfa, 0xed, 0xfe];
    thin.extend(0x0100_000cu32.to_le_bytes());
    assert_eq!(archs_of_binary(&thin), ["aarch64"]);
    assert!(archs_of_binary(&fake_elf(0x16)).is_empty(), "s390");
    assert!(archs_of_binary(b"not a library").is_empty());
}

#[test]
fn foreign_binaries_land_in_their_platform_tuples() {
    let dir = tempfile::tempdir().unwrap();
    let so = dir.path().join("libtrms.so");
    std::fs::write(&so, fake_elf(0x3e)).unwrap();
    let dll = dir.path().join("trms.dll");
    std::fs::write(&dll, fake_pe(0x8664)).unwrap();
    let dylib = dir.path().join("libtrms.dylib");
    let universal = fake_universal(&[0x0100_0007, 0x0100_000c]);
    std::fs::write(&dylib, &universal).unwrap();
    let added = |spec: String| spec.parse::<AddedBinary>().unwrap();
    let out = dir.path().join("TRMS-fmi3.fmu");
    let config = Config::default();
    package_fmi3_with_binaries(
        &config,
        platform_named("linux64").unwrap(),
        "x86_64",
        &so,
        &[
            added(format!("win64={}", dll.display())),
            added(format!("darwin64={}", dylib.display())),
        ],
        &out,
    )
    .unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let binaries: Vec<String> = names(&archive)
        .into_iter()
        .filter(|n| n.starts_with("binaries/"))
        .collect();
    assert_eq!(
        binaries,
        [
            "binaries/aarch64-darwin/TRMS.dylib",
            "binaries/x86_64-darwin/TRMS.dylib",
            "binaries/x86_64-linux/TRMS.so",
            "binaries/x86_64-windows/TRMS.dll",
        ]
    );
    assert_eq!(
        entry(&mut archive, "binaries/aarch64-darwin/TRMS.dylib"),
        universal
    );
    let xml = String::from_utf8(entry(&mut archive, "modelDescription.xml")).unwrap();
    assert_eq!(xml, model_description_fmi3_xml(&config).unwrap());

    // A binary whose processor FMI 3.0 names no tuple for is refused,
    // naming the file.
    let s390 = dir.path().join("s390.so");
    std::fs::write(&s390, fake_elf(0x16)).unwrap();
    let e = package_fmi3_with_binaries(
        &config,
        platform_named("win64").unwrap(),
        "x86_64",
        &dll,
        &[added(format!("linux64={}", s390.display()))],
        &out,
    )
    .unwrap_err();
    assert!(matches!(e, PackageError::Architecture(_)), "{e}");
    assert!(e.to_string().contains("s390.so"), "{e}");
}

/// Every function of the FMI 3.0 headers (fmi3FunctionTypes.h) a
/// Co-Simulation and Model Exchange FMU exports: the common ones, Model
/// Exchange's and Co-Simulation's (not Scheduled Execution's).
const FMI3_FUNCTIONS: [&str; 74] = [
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3DoStep",
    // One binary, both standards: the FMI 2.0 entry point too.
    "fmi2Instantiate",
];

#[test]
#[ignore = "builds the release library"]
fn real_fmu_exports_every_fmi3_function() {
    let out = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(DEFAULT_FMI3_OUT);
    let fmu = package_fmi3_for(&Config::default(), None, &[], &out).unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    let binary = entry(&mut archive, "binaries/x86_64-linux/TRMS.so");
    assert_eq!(archs_of_binary(&binary), ["x86_64"]);
    let so = std::env::temp_dir().join(format!("TRMS-fmi3-{}.so", std::process::id()));
    std::fs::write(&so, binary).unwrap();
    let path = std::ffi::CString::new(so.to_str().unwrap()).unwrap();
    // SAFETY: loading our own library; its initializers do nothing.
    let handle = unsafe { libc::dlopen(path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
    assert!(!handle.is_null(), "dlopen failed");
    let missing: Vec<&str> = FMI3_FUNCTIONS
        .into_iter()
        .filter(|name| {
            let c = std::ffi::CString::new(*name).unwrap();
            // SAFETY: a valid handle and name.
            unsafe { libc::dlsym(handle, c.as_ptr()) }.is_null()
        })
        .collect();
    // SAFETY: the handle from dlopen, nothing of it in use.
    unsafe { libc::dlclose(handle) };
    std::fs::remove_file(&so).unwrap();
    assert!(missing.is_empty(), "not exported: {missing:?}");
}
