//! The benchmark's pieces: the FMU's binary loaded with dlopen (as an
//! importer does), the input cases, the in-process mirror of the FMU (the
//! same `Simulation` calls the FMI layer makes, for the work counters the
//! C API does not expose), and the exact-input reference.

#![allow(dead_code)]

pub mod closed_loop;

use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::time::Instant;

use trms::config::Config;
use trms::fmi2::types::*;
use trms::plant::{Inputs, Plant, State, STATES};
use trms::simulation::Simulation;
use trms::solver::{OdeSystem, Rosenbrock, SolverSettings, Statistics};

/// Simulated time of every case, s.
pub const HORIZON: f64 = 100.0;
/// Interval of the error grid, s: errors are taken at every 10 ms point.
pub const GRID: f64 = 0.01;

/// The input of a case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Signal {
    /// Um = 1.2 V from t = 0, Ut = 0.
    Step,
    /// Um = Ut = 2.5 sin(2 pi t) V.
    Sine,
}

impl Signal {
    pub fn name(self) -> &'static str {
        match self {
            Signal::Step => "step",
            Signal::Sine => "sine",
        }
    }
    /// (Um, Ut) at t.
    pub fn value(self, t: f64) -> [f64; 2] {
        match self {
            Signal::Step => [1.2, 0.0],
            Signal::Sine => {
                let u = 2.5 * (2.0 * std::f64::consts::PI * t).sin();
                [u, u]
            }
        }
    }
    /// (dUm/dt, dUt/dt) at t.
    pub fn slope(self, t: f64) -> [f64; 2] {
        match self {
            Signal::Step => [0.0, 0.0],
            Signal::Sine => {
                let w = 2.0 * std::f64::consts::PI;
                let d = 2.5 * w * (w * t).cos();
                [d, d]
            }
        }
    }
}

/// How the master passes the input over a communication step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// fmi2SetReal only: held over the step.
    Held,
    /// fmi2SetReal + fmi2SetRealInputDerivatives (order 1) with the
    /// signal's exact derivative at the communication point: a tangent
    /// ramp (it ends a little off the next sample, so the input jumps by
    /// about h^2/2 u'' at every communication point).
    Slopes,
    /// The same call with the secant slope (u(t+h) - u(t))/h, what a master
    /// interpolating a sampled input table passes: a continuous
    /// piecewise-linear input, no jumps.
    Secant,
}

impl Drive {
    pub fn name(self) -> &'static str {
        match self {
            Drive::Held => "held",
            Drive::Slopes => "slopes",
            Drive::Secant => "secant",
        }
    }
    /// The slope passed at t for a step h (None: no derivatives).
    pub fn slope(self, signal: Signal, t: f64, h: f64) -> Option<[f64; 2]> {
        match self {
            Drive::Held => None,
            Drive::Slopes => Some(signal.slope(t)),
            Drive::Secant => {
                let (a, b) = (signal.value(t), signal.value(t + h));
                Some([(b[0] - a[0]) / h, (b[1] - a[1]) / h])
            }
        }
    }
}

type Instantiate = unsafe extern "C" fn(
    Fmi2String,
    i32,
    Fmi2String,
    Fmi2String,
    *const Fmi2CallbackFunctions,
    Fmi2Boolean,
    Fmi2Boolean,
) -> Fmi2Component;
type Setup =
    unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, f64, f64, Fmi2Boolean, f64) -> Fmi2Status;
type Simple = unsafe extern "C" fn(Fmi2Component) -> Fmi2Status;
type Free = unsafe extern "C" fn(Fmi2Component);
type SetReal = unsafe extern "C" fn(Fmi2Component, *const u32, usize, *const f64) -> Fmi2Status;
type GetReal = unsafe extern "C" fn(Fmi2Component, *const u32, usize, *mut f64) -> Fmi2Status;
type SetDer =
    unsafe extern "C" fn(Fmi2Component, *const u32, usize, *const i32, *const f64) -> Fmi2Status;
type DoStep = unsafe extern "C" fn(Fmi2Component, f64, f64, Fmi2Boolean) -> Fmi2Status;
type SetString =
    unsafe extern "C" fn(Fmi2Component, *const u32, usize, *const Fmi2String) -> Fmi2Status;

/// The FMU unpacked in a temporary directory, its binary dlopen'ed.
pub struct Fmu {
    _dir: tempfile::TempDir,
    handle: *mut c_void,
    guid: CString,
    resources: CString,
    vr: [u32; 4],
    instantiate: Instantiate,
    setup: Setup,
    enter_init: Simple,
    exit_init: Simple,
    terminate: Simple,
    free: Free,
    set_real: SetReal,
    get_real: GetReal,
    set_der: SetDer,
    do_step: DoStep,
    /// `fmi2SetString` and the value reference of the structural parameter
    /// `model`, if the FMU has one (TRMS.fmu; not the RK4 peer, which
    /// exports no string setter).
    model_setter: Option<(SetString, u32)>,
    /// The configuration the FMU's resources carry (for the mirror).
    pub config: Config,
}

extern "C" fn quiet_logger(
    _env: Fmi2ComponentEnvironment,
    _name: Fmi2String,
    status: Fmi2Status,
    _category: Fmi2String,
    message: Fmi2String,
) {
    if status >= Fmi2Status::Warning && !message.is_null() {
        // SAFETY: the FMU passes a NUL-terminated message.
        let m = unsafe { CStr::from_ptr(message) }.to_string_lossy();
        eprintln!("FMU: {m}");
    }
}

fn logger() -> Fmi2CallbackLogger {
    type Fixed =
        extern "C" fn(Fmi2ComponentEnvironment, Fmi2String, Fmi2Status, Fmi2String, Fmi2String);
    // SAFETY: the FMU calls the logger with the 5 fixed arguments only (a
    // preformatted message); on x86_64 System V they are passed as for a
    // non-variadic call (as in tests/fmi2_api.rs).
    unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(quiet_logger) }
}

/// The value of attribute `attr` in the first element of `xml` whose text
/// contains `anchor` (enough for the generated modelDescription.xml).
fn attribute(xml: &str, anchor: &str, attr: &str) -> String {
    let at = xml
        .find(anchor)
        .unwrap_or_else(|| panic!("{anchor} not in the model description"));
    let start = xml[..at].rfind('<').unwrap();
    let end = at + xml[at..].find('>').unwrap();
    let element = &xml[start..end];
    let key = format!("{attr}=\"");
    let k = element
        .find(&key)
        .unwrap_or_else(|| panic!("no {attr} in {element}"))
        + key.len();
    element[k..k + element[k..].find('"').unwrap()].to_string()
}

impl Fmu {
    /// Unpacks `fmu` and loads `binaries/linux64/<modelIdentifier>.so`.
    pub fn load(fmu: &Path) -> Fmu {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = std::fs::File::open(fmu)
            .unwrap_or_else(|e| panic!("{}: {e} (build it: cargo fmu)", fmu.display()));
        zip::ZipArchive::new(file)
            .expect("FMU is a zip")
            .extract(dir.path())
            .expect("unzip");
        let xml = std::fs::read_to_string(dir.path().join("modelDescription.xml")).unwrap();
        let id = attribute(&xml, "<CoSimulation", "modelIdentifier");
        let guid = attribute(&xml, "<fmiModelDescription", "guid");
        let vr = ["\"Um\"", "\"Ut\"", "\"pitch\"", "\"yaw\""].map(|n| {
            attribute(&xml, &format!("name={n}"), "valueReference")
                .parse()
                .unwrap()
        });
        let model_vr = xml.contains("name=\"model\"").then(|| {
            attribute(&xml, "name=\"model\"", "valueReference")
                .parse()
                .unwrap()
        });
        let so = dir.path().join(format!("binaries/linux64/{id}.so"));
        let cso = CString::new(so.to_str().unwrap()).unwrap();
        // SAFETY: loading a shared library; its initializers are Rust's.
        let handle = unsafe { libc::dlopen(cso.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        assert!(!handle.is_null(), "dlopen {} failed", so.display());
        let sym = |name: &str| -> *mut c_void {
            let c = CString::new(name).unwrap();
            // SAFETY: handle is a live library.
            let p = unsafe { libc::dlsym(handle, c.as_ptr()) };
            assert!(!p.is_null(), "{name} not exported");
            p
        };
        // SAFETY: fmi2SetString is the FMI 2.0 function of that name, whose
        // C signature `SetString` transcribes.
        let model_setter = model_vr.map(|vr| unsafe {
            (
                std::mem::transmute::<*mut c_void, SetString>(sym("fmi2SetString")),
                vr,
            )
        });
        let resources_dir = dir.path().join("resources");
        let config_file = resources_dir.join("config.toml");
        let config = if config_file.is_file() {
            Config::load(&config_file).expect("resources/config.toml")
        } else {
            Config::default()
        };
        let resources = CString::new(format!("file://{}", resources_dir.display())).unwrap();
        // SAFETY: each symbol is the FMI 2.0 function of that name, whose C
        // signature the types above transcribe.
        unsafe {
            Fmu {
                instantiate: std::mem::transmute::<*mut c_void, Instantiate>(sym(
                    "fmi2Instantiate",
                )),
                setup: std::mem::transmute::<*mut c_void, Setup>(sym("fmi2SetupExperiment")),
                enter_init: std::mem::transmute::<*mut c_void, Simple>(sym(
                    "fmi2EnterInitializationMode",
                )),
                exit_init: std::mem::transmute::<*mut c_void, Simple>(sym(
                    "fmi2ExitInitializationMode",
                )),
                terminate: std::mem::transmute::<*mut c_void, Simple>(sym("fmi2Terminate")),
                free: std::mem::transmute::<*mut c_void, Free>(sym("fmi2FreeInstance")),
                set_real: std::mem::transmute::<*mut c_void, SetReal>(sym("fmi2SetReal")),
                get_real: std::mem::transmute::<*mut c_void, GetReal>(sym("fmi2GetReal")),
                set_der: std::mem::transmute::<*mut c_void, SetDer>(sym(
                    "fmi2SetRealInputDerivatives",
                )),
                do_step: std::mem::transmute::<*mut c_void, DoStep>(sym("fmi2DoStep")),
                model_setter,
                _dir: dir,
                handle,
                guid: CString::new(guid).unwrap(),
                resources,
                vr,
                config,
            }
        }
    }

    /// One run of `signal` over [`HORIZON`] at communication step `h` with
    /// relative tolerance `rtol` (`None`: the FMU's default, tolerance not
    /// defined in fmi2SetupExperiment). Each communication step is what a
    /// master does: fmi2SetReal(Um, Ut) [+ fmi2SetRealInputDerivatives],
    /// fmi2DoStep, fmi2GetReal(pitch, yaw). Returns (pitch, yaw) after every
    /// step (into a buffer allocated before the clock starts) and the wall
    /// time of the stepping loop alone, s.
    pub fn run(
        &self,
        signal: Signal,
        drive: Drive,
        h: f64,
        rtol: Option<f64>,
    ) -> (Vec<[f64; 2]>, f64) {
        self.run_model(None, signal, drive, h, rtol)
    }

    /// [`Fmu::run`] with the structural parameter `model` set to `model`
    /// (fmi2SetString in instantiated) when given: `c"full"` runs the
    /// 61-state bond graph behind the same loop.
    pub fn run_model(
        &self,
        model: Option<&CStr>,
        signal: Signal,
        drive: Drive,
        h: f64,
        rtol: Option<f64>,
    ) -> (Vec<[f64; 2]>, f64) {
        let n = (HORIZON / h).round() as usize;
        let mut out = vec![[0.0f64; 2]; n];
        let callbacks = Fmi2CallbackFunctions {
            logger: Some(logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        let name = c"trms-bench";
        let ok = |s: Fmi2Status, what: &str| assert!(s <= Fmi2Status::Warning, "{what}: {s:?}");
        let inputs = [self.vr[0], self.vr[1]];
        let outputs = [self.vr[2], self.vr[3]];
        let orders = [1i32, 1];
        // SAFETY: the FMI 2.0 calling sequence with valid pointers.
        let elapsed = unsafe {
            let c = (self.instantiate)(
                name.as_ptr(),
                fmi2_type::CO_SIMULATION,
                self.guid.as_ptr(),
                self.resources.as_ptr() as *const c_char,
                &callbacks,
                FMI2_FALSE,
                FMI2_FALSE,
            );
            assert!(!c.is_null(), "fmi2Instantiate failed");
            if let Some(m) = model {
                let (set_string, vr) = self
                    .model_setter
                    .expect("this FMU has no parameter 'model'");
                ok(set_string(c, &vr, 1, &m.as_ptr()), "fmi2SetString(model)");
            }
            ok(
                (self.setup)(
                    c,
                    rtol.is_some() as i32,
                    rtol.unwrap_or(0.0),
                    0.0,
                    FMI2_FALSE,
                    0.0,
                ),
                "setup",
            );
            ok((self.enter_init)(c), "enter init");
            ok((self.exit_init)(c), "exit init");
            let start = Instant::now();
            for (k, o) in out.iter_mut().enumerate() {
                let t = k as f64 * h;
                let u = signal.value(t);
                ok(
                    (self.set_real)(c, inputs.as_ptr(), 2, u.as_ptr()),
                    "fmi2SetReal",
                );
                if let Some(d) = drive.slope(signal, t, h) {
                    ok(
                        (self.set_der)(c, inputs.as_ptr(), 2, orders.as_ptr(), d.as_ptr()),
                        "fmi2SetRealInputDerivatives",
                    );
                }
                ok((self.do_step)(c, t, h, FMI2_TRUE), "fmi2DoStep");
                ok(
                    (self.get_real)(c, outputs.as_ptr(), 2, o.as_mut_ptr()),
                    "fmi2GetReal",
                );
            }
            let elapsed = start.elapsed().as_secs_f64();
            ok((self.terminate)(c), "terminate");
            (self.free)(c);
            elapsed
        };
        (out, elapsed)
    }

    /// The PID closed loop ([`closed_loop::Controller`]) over [`HORIZON`]
    /// at communication step `h`: after each fmi2DoStep, fmi2GetReal(pitch,
    /// yaw), the controller, fmi2SetReal(Um, Ut) before the next. Returns
    /// (pitch, yaw) after every step and the wall time of the loop
    /// (controller included: a few ns), s.
    pub fn pid(&self, h: f64, rtol: Option<f64>) -> (Vec<[f64; 2]>, f64) {
        let n = (HORIZON / h).round() as usize;
        let mut out = vec![[0.0f64; 2]; n];
        let callbacks = Fmi2CallbackFunctions {
            logger: Some(logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        let ok = |s: Fmi2Status, what: &str| assert!(s <= Fmi2Status::Warning, "{what}: {s:?}");
        let inputs = [self.vr[0], self.vr[1]];
        let outputs = [self.vr[2], self.vr[3]];
        let mut controller = closed_loop::Controller::default();
        // SAFETY: the FMI 2.0 calling sequence with valid pointers.
        unsafe {
            let c = (self.instantiate)(
                c"trms-bench".as_ptr(),
                fmi2_type::CO_SIMULATION,
                self.guid.as_ptr(),
                self.resources.as_ptr() as *const c_char,
                &callbacks,
                FMI2_FALSE,
                FMI2_FALSE,
            );
            assert!(!c.is_null(), "fmi2Instantiate failed");
            let tol = (rtol.is_some() as i32, rtol.unwrap_or(0.0));
            ok((self.setup)(c, tol.0, tol.1, 0.0, FMI2_FALSE, 0.0), "setup");
            ok((self.enter_init)(c), "enter init");
            ok((self.exit_init)(c), "exit init");
            let mut y = [0.0f64; 2];
            ok(
                (self.get_real)(c, outputs.as_ptr(), 2, y.as_mut_ptr()),
                "fmi2GetReal",
            );
            let start = Instant::now();
            for (k, o) in out.iter_mut().enumerate() {
                let t = k as f64 * h;
                let u = controller.commands(t, y[0], y[1], h);
                ok(
                    (self.set_real)(c, inputs.as_ptr(), 2, u.as_ptr()),
                    "fmi2SetReal",
                );
                ok((self.do_step)(c, t, h, FMI2_TRUE), "fmi2DoStep");
                ok(
                    (self.get_real)(c, outputs.as_ptr(), 2, y.as_mut_ptr()),
                    "fmi2GetReal",
                );
                *o = y;
            }
            let elapsed = start.elapsed().as_secs_f64();
            ok((self.terminate)(c), "terminate");
            (self.free)(c);
            (out, elapsed)
        }
    }

    /// The minimum wall time of `reps` runs (and the last trajectory).
    pub fn timed(
        &self,
        signal: Signal,
        drive: Drive,
        h: f64,
        rtol: Option<f64>,
        reps: usize,
    ) -> (Vec<[f64; 2]>, f64) {
        let mut best = f64::INFINITY;
        let mut traj = Vec::new();
        for _ in 0..reps.max(1) {
            let (t, e) = self.run(signal, drive, h, rtol);
            best = best.min(e);
            traj = t;
        }
        (traj, best)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: no instance outlives `run`.
        unsafe { libc::dlclose(self.handle) };
    }
}

/// The unclamped commands at the simulation's time and their slopes (what
/// the FMI layer reads before changing one input).
fn current_signal(sim: &Simulation) -> ([f64; 2], [f64; 2]) {
    let s = sim.input_signal();
    (s.commanded_at(sim.time()), s.slope)
}

/// The same case run in-process through `Simulation`, making exactly the
/// calls the FMI layer makes (src/fmi2/instance.rs: `set_input` per
/// variable, then `set_input_derivatives` per variable, then `step`), so
/// that the trajectory is the FMU's bit for bit (checked by the caller)
/// and the integrator's counters can be read.
pub fn mirror(
    config: &Config,
    signal: Signal,
    drive: Drive,
    h: f64,
    rtol: f64,
) -> (Vec<[f64; 2]>, Statistics) {
    let plant = config.plant().expect("valid config");
    let mut sim = Simulation::at_rest(plant, rtol).expect("simulation");
    sim.set_inputs(0.0, 0.0).unwrap();
    let n = (HORIZON / h).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * h;
        let u = signal.value(t);
        for (j, &x) in u.iter().enumerate() {
            let (mut v, mut slope) = current_signal(&sim);
            v[j] = x;
            slope[j] = 0.0;
            sim.set_input_slopes(slope[0], slope[1]).unwrap();
            sim.set_inputs(v[0], v[1]).unwrap();
        }
        if let Some(d) = drive.slope(signal, t, h) {
            for (j, &d) in d.iter().enumerate() {
                let (_, mut slope) = current_signal(&sim);
                slope[j] = d;
                sim.set_input_slopes(slope[0], slope[1]).unwrap();
            }
        }
        sim.step(h).expect("step");
        out.push([sim.state()[0], sim.state()[1]]);
    }
    (out, sim.statistics())
}

/// The plant with the input as an exact function of time (no holding, no
/// ramps): the continuous problem scipy solves.
struct ExactInput<'a> {
    plant: &'a Plant,
    signal: Signal,
}

impl ExactInput<'_> {
    fn u(&self, t: f64) -> Inputs {
        let [um, ut] = self.signal.value(t);
        Inputs { um, ut }
    }
}

impl OdeSystem<STATES> for ExactInput<'_> {
    fn rhs(&self, t: f64, x: &State) -> State {
        self.plant.derivatives(x, &self.u(t))
    }
    fn jacobian(&self, t: f64, x: &State, _fx: &State) -> nalgebra::SMatrix<f64, STATES, STATES> {
        self.plant.jacobian(x, &self.u(t))
    }
    fn time_derivative(&self, t: f64, x: &State, _fx: &State) -> State {
        // Central difference: truncation ~1e-12 f''' , rounding ~eps/1e-6.
        let d = 1e-6;
        (self.rhs(t + d, x) - self.rhs(t - d, x)) / (2.0 * d)
    }
}

/// The exact-input solution at every [`GRID`] point, integrated point to
/// point (exact stops) with the library's Rodas4 at `rtol` and the
/// simulation's absolute-tolerance scaling.
pub fn exact_reference(config: &Config, signal: Signal, rtol: f64) -> Vec<[f64; 2]> {
    let plant = config.plant().expect("valid config");
    let b = plant.beam();
    let p = plant.parameters();
    let scale = State::from([1.0, 1.0, b.iy, b.iz, 10.0 * p.Jmrz, 10.0 * p.Jtry, 1.0, 1.0]);
    let mut solver = Rosenbrock::new(SolverSettings {
        rtol,
        atol: scale * rtol,
        max_step: f64::INFINITY,
        max_steps_per_call: 10_000_000,
    })
    .unwrap();
    let ode = ExactInput {
        plant: &plant,
        signal,
    };
    let mut x = plant.rest_state();
    let n = (HORIZON / GRID).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (t0, t1) = (k as f64 * GRID, (k + 1) as f64 * GRID);
        solver.integrate(&ode, t0, &mut x, t1).expect("reference");
        out.push([x[0], x[1]]);
    }
    out
}

/// Max over the [`GRID`] points of max(|d pitch|, |d yaw|), rad, of a
/// trajectory sampled every `h` against a reference on the grid.
pub fn max_error(traj: &[[f64; 2]], h: f64, reference: &[[f64; 2]]) -> f64 {
    let every = (GRID / h).round() as usize;
    assert!(
        every >= 1 && (every as f64 * h - GRID).abs() < 1e-12,
        "h must divide the grid"
    );
    let mut e: f64 = 0.0;
    for (k, r) in reference.iter().enumerate() {
        let s = traj[(k + 1) * every - 1];
        e = e.max((s[0] - r[0]).abs()).max((s[1] - r[1]).abs());
    }
    e
}

/// Where the FMU is: `TRMS_FMU`, else `<crate>/target/fmu/TRMS.fmu`.
pub fn fmu_path() -> PathBuf {
    std::env::var_os("TRMS_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("target/fmu/TRMS.fmu")
        })
}

/// The reference of a case: the full plant by Rodas4 at rtol 1e-12 between
/// the same inputs as the FMU gets at every communication step `h` (held or
/// ramped: `drive`), or, with `drive = None`, in the same PID closed loop.
/// Independent of the FMU's integration after input changes (the
/// exponential split) and of its stepping past communication points.
pub fn input_reference(
    config: &Config,
    signal: Signal,
    drive: Option<Drive>,
    h: f64,
) -> Vec<[f64; 2]> {
    let plant = config.plant().expect("valid config");
    let mut r = closed_loop::Reference::new(plant);
    let mut controller = closed_loop::Controller::default();
    let n = (HORIZON / h).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * h;
        let (u, slope) = match drive {
            None => (controller.commands(t, r.x[0], r.x[1], h), [0.0; 2]),
            Some(d) => (signal.value(t), d.slope(signal, t, h).unwrap_or([0.0; 2])),
        };
        r.step(t, h, u, slope);
        out.push([r.x[0], r.x[1]]);
    }
    out
}

/// Max over every communication point up to `until` s of max(|d pitch|,
/// |d yaw|), rad (both trajectories at the same step `h`).
pub fn max_error_until(traj: &[[f64; 2]], reference: &[[f64; 2]], h: f64, until: f64) -> f64 {
    let n = ((until / h).round() as usize).min(traj.len());
    traj[..n]
        .iter()
        .zip(reference)
        .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
        .fold(0.0, f64::max)
}

/// Builds the peer FMU (benches/peer: docs/model.md in C, fixed-step RK4 with
/// 0.25 ms substeps) with the system C compiler (`CC`, default `cc`) and
/// packages it like TRMS.fmu (modelDescription.xml and
/// binaries/linux64/TRMS_RK4.so in a zip) at `dir`/TRMS_RK4.fmu.
pub fn build_peer(dir: &Path) -> PathBuf {
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("benches/peer");
    let build = tempfile::tempdir().expect("temp dir");
    let so = build.path().join("TRMS_RK4.so");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = std::process::Command::new(&cc)
        .args(["-O2", "-shared", "-fPIC", "-o"])
        .arg(&so)
        .arg(src.join("trms_rk4.c"))
        .arg("-lm")
        .status()
        .unwrap_or_else(|e| panic!("{cc}: {e} (the peer needs a C compiler)"));
    assert!(status.success(), "{cc} failed on benches/peer/trms_rk4.c");
    let fmu = dir.join("TRMS_RK4.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    zip.start_file("modelDescription.xml", options).unwrap();
    std::io::Write::write_all(
        &mut zip,
        &std::fs::read(src.join("modelDescription.xml")).unwrap(),
    )
    .unwrap();
    zip.start_file("binaries/linux64/TRMS_RK4.so", options)
        .unwrap();
    std::io::Write::write_all(&mut zip, &std::fs::read(&so).unwrap()).unwrap();
    zip.finish().unwrap();
    fmu
}
