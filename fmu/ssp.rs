//! The closed loop as an SSP 1.0 file (System Structure and
//! Parameterization, Modelica Association 2019): `TRMS_closed_loop.ssp`, a
//! zip with `SystemStructure.ssd` and the two FMUs in `resources/`.
//!
//! The system: component `trms` (TRMS.fmu) and component `pid`
//! (TRMS_PID.fmu); `pid.Um -> trms.Um`, `pid.Ut -> trms.Ut`,
//! `trms.pitch -> pid.pitch`, `trms.yaw -> pid.yaw`. The references enter
//! through the system's input connectors `pitch_ref`, `yaw_ref` (connected
//! to the PID's inputs of the same names), and the angles and commands
//! leave through its output connectors, so a master drives and reads the
//! loop at the system level (fmpy's `simulate_ssp(input=...)`) or sets the
//! PID's inputs directly (libcosim's manipulators).
//!
//! The text is deterministic (no date), so it can be checked byte for byte.

use std::path::{Path, PathBuf};

use crate::package::{write_archive, PackageError};
use crate::variables::model_description::{real, Xml, DEFAULT_EXPERIMENT};
use crate::variables::units::{exponents, BASE_NAMES};

/// The default output path, relative to the crate.
pub const DEFAULT_SSP_OUT: &str = "target/fmu/TRMS_closed_loop.ssp";

/// A connector: name, kind, unit.
type Connector = (&'static str, &'static str, &'static str);

/// The components: name, source, connectors.
const COMPONENTS: [(&str, &str, &[Connector]); 2] = [
    (
        "trms",
        "resources/TRMS.fmu",
        &[
            ("Um", "input", "V"),
            ("Ut", "input", "V"),
            ("pitch", "output", "rad"),
            ("yaw", "output", "rad"),
        ],
    ),
    (
        "pid",
        "resources/TRMS_PID.fmu",
        &[
            ("pitch_ref", "input", "rad"),
            ("yaw_ref", "input", "rad"),
            ("pitch", "input", "rad"),
            ("yaw", "input", "rad"),
            ("Um", "output", "V"),
            ("Ut", "output", "V"),
        ],
    ),
];

/// The system's own connectors.
const SYSTEM: [Connector; 6] = [
    ("pitch_ref", "input", "rad"),
    ("yaw_ref", "input", "rad"),
    ("pitch", "output", "rad"),
    ("yaw", "output", "rad"),
    ("Um", "output", "V"),
    ("Ut", "output", "V"),
];

/// The connections: (start element, start connector, end element, end
/// connector); an empty element is the system itself.
const CONNECTIONS: [(&str, &str, &str, &str); 10] = [
    ("pid", "Um", "trms", "Um"),
    ("pid", "Ut", "trms", "Ut"),
    ("trms", "pitch", "pid", "pitch"),
    ("trms", "yaw", "pid", "yaw"),
    ("", "pitch_ref", "pid", "pitch_ref"),
    ("", "yaw_ref", "pid", "yaw_ref"),
    ("trms", "pitch", "", "pitch"),
    ("trms", "yaw", "", "yaw"),
    ("pid", "Um", "", "Um"),
    ("pid", "Ut", "", "Ut"),
];

fn connectors(x: &mut Xml, list: &[Connector]) {
    x.open("ssd:Connectors", &[]);
    for (name, kind, unit) in list {
        x.open(
            "ssd:Connector",
            &[("name", (*name).into()), ("kind", (*kind).into())],
        );
        x.empty("ssc:Real", &[("unit", (*unit).into())]);
        x.close("ssd:Connector");
    }
    x.close("ssd:Connectors");
}

/// `SystemStructure.ssd`.
pub fn system_structure() -> Result<String, PackageError> {
    let mut x = Xml::document();
    x.open(
        "ssd:SystemStructureDescription",
        &[
            (
                "xmlns:ssc",
                "http://ssp-standard.org/SSP1/SystemStructureCommon".into(),
            ),
            (
                "xmlns:ssd",
                "http://ssp-standard.org/SSP1/SystemStructureDescription".into(),
            ),
            ("version", "1.0".into()),
            ("name", "TRMS_closed_loop".into()),
            (
                "generationTool",
                format!("trms {}", env!("CARGO_PKG_VERSION")),
            ),
        ],
    );
    x.open(
        "ssd:System",
        &[
            ("name", "closed_loop".into()),
            (
                "description",
                "The TRMS plant under the seed paper's PID control (section 4, Fig. 29, Table 2)"
                    .into(),
            ),
        ],
    );
    connectors(&mut x, &SYSTEM);
    x.open("ssd:Elements", &[]);
    for (name, source, list) in COMPONENTS {
        x.open(
            "ssd:Component",
            &[
                ("name", name.into()),
                ("type", "application/x-fmu-sharedlibrary".into()),
                ("source", source.into()),
            ],
        );
        connectors(&mut x, list);
        x.close("ssd:Component");
    }
    x.close("ssd:Elements");
    x.open("ssd:Connections", &[]);
    for (from, a, to, b) in CONNECTIONS {
        let mut attributes = Vec::new();
        if !from.is_empty() {
            attributes.push(("startElement", from.to_string()));
        }
        attributes.push(("startConnector", a.to_string()));
        if !to.is_empty() {
            attributes.push(("endElement", to.to_string()));
        }
        attributes.push(("endConnector", b.to_string()));
        x.empty("ssd:Connection", &attributes);
    }
    x.close("ssd:Connections");
    x.close("ssd:System");
    x.open("ssd:Units", &[]);
    for unit in ["V", "rad"] {
        let e = exponents(unit).map_err(|e| PackageError::Library(e.to_string()))?;
        let base: Vec<(&str, String)> = BASE_NAMES
            .iter()
            .zip(e)
            .filter(|(_, p)| *p != 0)
            .map(|(n, p)| (*n, p.to_string()))
            .collect();
        x.open("ssc:Unit", &[("name", unit.into())]);
        x.empty("ssc:BaseUnit", &base);
        x.close("ssc:Unit");
    }
    x.close("ssd:Units");
    let (start, stop, _) = DEFAULT_EXPERIMENT;
    x.empty(
        "ssd:DefaultExperiment",
        &[("startTime", real(start)), ("stopTime", real(stop))],
    );
    x.close("ssd:SystemStructureDescription");
    Ok(x.out)
}

/// Writes the SSP at `out` with the FMUs at `trms` and `pid` (as packaged
/// by [`crate::package::package_for`] and
/// [`crate::package::package_pid_for`]).
pub fn write_ssp(trms: &Path, pid: &Path, out: &Path) -> Result<PathBuf, PackageError> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|source| PackageError::Io {
            path: p.to_path_buf(),
            source,
        })
    };
    let (a, b) = (read(trms)?, read(pid)?);
    let ssd = system_structure()?;
    write_archive(
        out,
        &[
            ("SystemStructure.ssd".into(), ssd.as_bytes()),
            (COMPONENTS[0].1.into(), &a),
            (COMPONENTS[1].1.into(), &b),
        ],
    )
}
