//! The linear model written out: JSON (every matrix as rows, with the
//! names and the modes) and a MATLAB MAT file (level 5, the format
//! MATLAB's `load` and scipy.io.loadmat read) through the `matrw` crate
//! (pure Rust, maintained; `matfile` only reads). The MAT file holds
//! A, B, C, D, x0, u0, the eigenvalues (complex column) and the names as
//! cell arrays of strings; it is read back after writing, because
//! `matrw::save_matfile_v7` does not report write errors itself.

use std::path::Path;

use matrw::{load_matfile, save_matfile_v7, MatFile, MatVariable, MatlabType, NumericArray};
use nalgebra::DMatrix;
use serde_json::{json, Value};

use super::modes::Mode;
use super::LinearModel;

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The file could not be written.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: String,
        /// The reason.
        message: String,
    },
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        m.row_iter()
            .map(|r| Value::Array(r.iter().map(|&x| json!(x)).collect()))
            .collect(),
    )
}

/// The model and its modes as JSON.
pub fn to_json(model: &LinearModel, modes: &[Mode]) -> Value {
    let x = &model.point.state;
    json!({
        "operating_point": {
            "state": model.states.iter().enumerate().map(|(k, n)| (n.to_string(), json!(x[k]))).collect::<serde_json::Map<_, _>>(),
            "inputs": { "Um": model.point.inputs.um, "Ut": model.point.inputs.ut },
        },
        "states": model.states,
        "inputs": model.inputs,
        "outputs": model.outputs,
        "A": rows(&model.a),
        "B": rows(&model.b),
        "C": rows(&model.c),
        "D": rows(&model.d),
        "modes": modes.iter().map(|m| json!({
            "eigenvalue": { "re": m.eigenvalue.re, "im": m.eigenvalue.im },
            "mode": m.name,
            "natural_frequency": m.natural_frequency,
            "damping": m.damping,
            "controllable": m.controllable(),
            "observable_from_pitch_and_yaw": m.observable(),
            "controllability": m.controllability,
            "observability": m.observability,
        })).collect::<Vec<_>>(),
        "controllable": modes.iter().all(Mode::controllable),
        "observable_from_pitch_and_yaw": modes.iter().all(Mode::observable),
    })
}

fn matrix(m: &DMatrix<f64>) -> MatVariable {
    // nalgebra stores column-major, as MATLAB does.
    let data: Vec<f64> = m.as_slice().to_vec();
    // The dimensions match the data by construction.
    MatVariable::NumericArray(
        NumericArray::new(vec![m.nrows(), m.ncols()], MatlabType::from(data), None)
            .expect("dimensions match the data"),
    )
}

fn names(list: &[&str]) -> MatVariable {
    MatVariable::from(
        list.iter()
            .map(|&s| MatVariable::from(s))
            .collect::<Vec<_>>(),
    )
}

/// Writes the MAT file: A, B, C, D, x0, u0, eigenvalues, the state,
/// input, output and mode names.
pub fn write_mat(path: &Path, model: &LinearModel, modes: &[Mode]) -> Result<(), ExportError> {
    let fail = |message: String| ExportError::Write {
        path: path.display().to_string(),
        message,
    };
    let text = path
        .to_str()
        .ok_or_else(|| fail("the path is not UTF-8".into()))?;
    let n = model.states.len();
    let mut mat = MatFile::new();
    mat.insert("A", matrix(&model.a));
    mat.insert("B", matrix(&model.b));
    mat.insert("C", matrix(&model.c));
    mat.insert("D", matrix(&model.d));
    mat.insert(
        "x0",
        matrix(&DMatrix::from_fn(n, 1, |i, _| model.point.state[i])),
    );
    mat.insert(
        "u0",
        matrix(&DMatrix::from_row_slice(
            2,
            1,
            &[model.point.inputs.um, model.point.inputs.ut],
        )),
    );
    let re: Vec<f64> = modes.iter().map(|m| m.eigenvalue.re).collect();
    let im: Vec<f64> = modes.iter().map(|m| m.eigenvalue.im).collect();
    mat.insert(
        "eigenvalues",
        MatVariable::NumericArray(
            NumericArray::new(
                vec![modes.len(), 1],
                MatlabType::from(re),
                Some(MatlabType::from(im)),
            )
            .expect("dimensions match the data"),
        ),
    );
    mat.insert("state_names", names(&model.states));
    mat.insert("input_names", names(&model.inputs));
    mat.insert("output_names", names(&model.outputs));
    let mode_names: Vec<&str> = modes.iter().map(|m| m.name).collect();
    mat.insert("mode_names", names(&mode_names));
    save_matfile_v7(text, mat, false).map_err(|e| fail(e.to_string()))?;
    // Read back: the writer ignores I/O errors, the reader does not.
    let back = load_matfile(text).map_err(|e| fail(format!("written but unreadable: {e}")))?;
    if !back.contains("A") || !back.contains("mode_names") {
        return Err(fail("written but incomplete".into()));
    }
    Ok(())
}

/// A matrix as text: a header of column names, one named row per line.
fn table(title: &str, m: &DMatrix<f64>, rows: &[&str], columns: &[&str]) -> String {
    let mut s = format!("{title} ({} x {}):\n{:>18}", m.nrows(), m.ncols(), "");
    for c in columns {
        s += &format!(" {c:>12}");
    }
    s.push('\n');
    for (i, r) in rows.iter().enumerate() {
        s += &format!("{r:>18}");
        for j in 0..m.ncols() {
            s += &format!(" {:>12.5e}", m[(i, j)]);
        }
        s.push('\n');
    }
    s
}

/// The model and its modes as text for a terminal: the operating point,
/// A, B, C, D with named rows and columns, the eigenvalues with their
/// physical modes, and the controllability and observability statement.
pub fn to_text(model: &LinearModel, modes: &[Mode]) -> String {
    let p = &model.point;
    let mut s = String::from("operating point:\n");
    for (k, n) in model.states.iter().enumerate() {
        s += &format!("  {n:>8} = {:.10}\n", p.state[k]);
    }
    s += &format!(
        "  {:>8} = {:.10} V\n  {:>8} = {:.10} V\n\n",
        "Um", p.inputs.um, "Ut", p.inputs.ut
    );
    s += &table("A", &model.a, &model.states, &model.states);
    s += &table("B", &model.b, &model.states, &model.inputs);
    s += &table("C", &model.c, &model.outputs, &model.states);
    s += &table("D", &model.d, &model.outputs, &model.inputs);
    s += "\nmodes (slowest first):\n";
    s += &format!(
        "  {:>26} {:>12} {:>10} {:<22} {:>12} {:>12}\n",
        "eigenvalue (1/s)", "|lambda|", "damping", "mode", "ctrb(Um,Ut)", "obsv(pitch,yaw)"
    );
    for m in modes {
        let l = m.eigenvalue;
        s += &format!(
            "  {:>26} {:>12.6} {:>10.4} {:<22} {:>12.2e} {:>12.2e}\n",
            format!("{:.6} {:+.6}i", l.re, l.im),
            m.natural_frequency,
            m.damping,
            m.name,
            m.controllability,
            m.observability
        );
    }
    let uncontrollable: Vec<&str> = modes
        .iter()
        .filter(|m| !m.controllable())
        .map(|m| m.name)
        .collect();
    let unobservable: Vec<&str> = modes
        .iter()
        .filter(|m| !m.observable())
        .map(|m| m.name)
        .collect();
    let verdict = |bad: &[&str], what: &str| {
        if bad.is_empty() {
            format!("{what}: yes (every mode passes the PBH test)\n")
        } else {
            format!("{what}: no, not: {}\n", bad.join(", "))
        }
    };
    s += &verdict(&uncontrollable, "\n(A, B) controllable from Um, Ut");
    s += &verdict(&unobservable, "(A, C) observable from pitch and yaw");
    s
}
