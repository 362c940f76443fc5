//! The closed loop as an SSP 1.0 file (System Structure and
//! Parameterization, Modelica Association 2019): `TRMS_closed_loop.ssp`, a
//! zip with `SystemStructure.ssd` and the two FMUs in `resources/`.
//!
//! The system: component `trms` (TRMS.fmu) and component `pid`
//! (TRMS_PID.fmu); `pid.Um -> trms.Um`, `pid.Ut -> trms.Ut`,
//! `trms.pitch -> pid.pitch`, `trms.yaw -> pid.yaw`. The references are
//! the PID's inputs `pitch_ref`, `yaw_ref`, left unconnected and undeclared
//! in the SSD: the master sets them (libcosim's override manipulator,
//! fmpy's parameter set, OMSimulator's `setReal`). Two choices made for
//! the importers there are: no system-level connectors (libcosim 0.10's
//! SSP parser requires `startElement` on every connection, so a connection
//! from the system's own connector is refused: "No such node
//! (<xmlattr>.startElement)"), and no declared but unconnected input
//! connector (fmpy's `simulate_ssp` sets every declared input connector to
//! its connection's value, 0 when unconnected, at every step, which would
//! overwrite the reference).
//!
//! The system carries, as its last child, OpenModelica's vendor
//! annotation naming its master (`oms:FixedStepMaster`, stepped at the
//! default experiment's step): OMSimulator (v3.0.0) takes a system's type
//! (weakly coupled co-simulation) only from that annotation and fails the
//! import without it ("[NewSystem] internal error"). A vendor annotation
//! is legal SSP 1.0 (`ssc:Annotation` holds any content) and the other
//! tools ignore it.
//!
//! The text is deterministic (no date), so it can be checked byte for byte.

use std::path::{Path, PathBuf};

use crate::{write_archive, PackageError};
use trms::variables::model_description::{real, Xml, DEFAULT_EXPERIMENT};
use trms::variables::units::base_unit;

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
            ("pitch", "input", "rad"),
            ("yaw", "input", "rad"),
            ("Um", "output", "V"),
            ("Ut", "output", "V"),
        ],
    ),
];

/// The namespace of OpenModelica's SSD annotations, as OMSimulator
/// writes and reads it.
pub const OMS_NAMESPACE: &str =
    "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd";

/// The connections: (start element, start connector, end element, end
/// connector).
const CONNECTIONS: [(&str, &str, &str, &str); 4] = [
    ("pid", "Um", "trms", "Um"),
    ("pid", "Ut", "trms", "Ut"),
    ("trms", "pitch", "pid", "pitch"),
    ("trms", "yaw", "pid", "yaw"),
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

/// OpenModelica's annotation of the system (see the module
/// documentation): a fixed-step master at the default experiment's step.
fn openmodelica_annotation(x: &mut Xml) {
    let (_, _, step) = DEFAULT_EXPERIMENT;
    x.open("ssd:Annotations", &[]);
    x.open("ssc:Annotation", &[("type", "org.openmodelica".into())]);
    x.open("oms:Annotations", &[]);
    x.open("oms:SimulationInformation", &[]);
    x.empty(
        "oms:FixedStepMaster",
        &[("description", "oms-ma".into()), ("stepSize", real(step))],
    );
    x.close("oms:SimulationInformation");
    x.close("oms:Annotations");
    x.close("ssc:Annotation");
    x.close("ssd:Annotations");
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
            ("xmlns:oms", OMS_NAMESPACE.into()),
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
                "The TRMS plant under the PID control of Srinivasarao, Samantaray and Ghoshal (section 4, Fig. 29, Table 2)"
                    .into(),
            ),
        ],
    );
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
        x.empty(
            "ssd:Connection",
            &[
                ("startElement", from.into()),
                ("startConnector", a.into()),
                ("endElement", to.into()),
                ("endConnector", b.into()),
            ],
        );
    }
    x.close("ssd:Connections");
    openmodelica_annotation(&mut x);
    x.close("ssd:System");
    x.open("ssd:Units", &[]);
    for unit in ["V", "rad"] {
        let base = base_unit(unit).map_err(|e| PackageError::Library(e.to_string()))?;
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
/// by [`crate::package_for`] and
/// [`crate::package_pid_for`]).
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
