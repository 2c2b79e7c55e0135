//! `crane design` and `crane identify` from Python: gains for a crane, and a crane from a log.

use std::path::PathBuf;

use crane_identify::{Options, Prior};
use crane_sim::design::Spec;
use crane_sim::experiment::Purpose;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::source::{file_error, resolve_for};

/// Designs the gains for the crane an experiment describes (`crane design`): a dict with
/// `toml` (the `[controller]` section), `report` (the design and its checks in words),
/// `poles` and `margins` per axis, `rope` [m].
#[pyfunction]
#[pyo3(signature = (experiment=None, *, poles=None, lqr=None, observer_poles=None, swing_damping=0.07, **overrides))]
pub fn design<'py>(
    py: Python<'py>,
    experiment: Option<&Bound<'py, PyAny>>,
    poles: Option<Vec<f64>>,
    lqr: Option<Vec<f64>>,
    observer_poles: Option<Vec<f64>>,
    swing_damping: f64,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec =
        Spec::checked(poles.as_deref(), lqr.as_deref(), observer_poles.as_deref(), swing_damping, &|n| {
            format!("{n}=")
        })
        .map_err(PyValueError::new_err)?;
    let e = resolve_for(experiment, None, overrides, Purpose::Design)?;
    let d = py
        .detach(|| crane_sim::design::design(&e.exp, &spec))
        .map_err(|m| PyValueError::new_err(format!("{}: {m}", e.file)))?;
    let out = PyDict::new(py);
    out.set_item("toml", crane_sim::design::to_toml(&d, &e.file))?;
    out.set_item("report", crane_sim::design::describe(&d))?;
    out.set_item("poles", d.poles.iter().map(|(k, l)| (k.to_vec(), l.to_vec())).collect::<Vec<_>>())?;
    out.set_item("margins", d.margins.iter().map(|m| m.to_vec()).collect::<Vec<_>>())?;
    out.set_item("rope", d.rope)?;
    Ok(out)
}

/// The first of the columns `names` the log has, with its name.
fn column<'a>(log: &Bound<'_, PyDict>, names: &[&'a str]) -> PyResult<Option<(Vec<f64>, &'a str)>> {
    for n in names {
        if let Some(v) = log.get_item(n)? {
            let v = if v.hasattr("tolist")? { v.call_method0("tolist")? } else { v };
            return v
                .extract::<Vec<f64>>()
                .map(|x| Some((x, *n)))
                .map_err(|_| PyValueError::new_err(format!("log column `{n}`: not a sequence of numbers")));
        }
    }
    Ok(None)
}

/// Fits the axis model (7)-(9) with Coulomb friction (15) to a log (`crane identify`): `log` a
/// CSV path, or a mapping of columns (`t`, `u_x`, `u_y`, `u_l`, `x`, `y`, `l` in SI, the
/// `_meas` columns preferred when present, `theta_x`, `theta_y` used when present); `crane` a
/// TOML file or text whose `[crane]` section gives `K_e`, `r_g`, `R_p`, `g` and the fallback
/// load mass (default: Table 1). A dict with `ok`, `toml` (the `[crane]` fragment, `None` when
/// nothing was identified), `summary`, `failures` and `result` (the JSON of `crane identify
/// --json`, as text).
#[pyfunction]
#[pyo3(signature = (log, crane=None, partial=false))]
pub fn identify<'py>(
    py: Python<'py>,
    log: &Bound<'py, PyAny>,
    crane: Option<&Bound<'py, PyAny>>,
    partial: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let data = if let Ok(d) = log.cast::<PyDict>() {
        let need = |names: &[&'static str]| -> PyResult<(Vec<f64>, &'static str)> {
            column(d, names)?.ok_or_else(|| {
                PyValueError::new_err(format!(
                    "log: no column `{}` (identification needs t, u_x, u_y, u_l, x, y, l)",
                    names[names.len() - 1]
                ))
            })
        };
        let t = need(&["t"])?.0;
        let u = [need(&["u_x"])?.0, need(&["u_y"])?.0, need(&["u_l"])?.0];
        let (qx, nx) = need(&["x_meas", "x"])?;
        let (qy, ny) = need(&["y_meas", "y"])?;
        let (ql, nl) = need(&["l_meas", "l"])?;
        let mut names = vec![nx, ny, nl];
        let theta = match (column(d, &["theta_x_meas", "theta_x"])?, column(d, &["theta_y_meas", "theta_y"])?)
        {
            (Some((a, na)), Some((b, nb))) => {
                names.extend([na, nb]);
                Some([a, b])
            }
            _ => None,
        };
        crane_identify::LogData::new("<log>", t, u, [qx, qy, ql], theta)
            .map_err(|e| file_error(&e, None))?
            .read_from(&names)
    } else {
        let p: PathBuf = log.extract().map_err(|_| {
            PyValueError::new_err("log: give a CSV path or a mapping of columns (a dict, a run's log)")
        })?;
        crane_identify::read_log(&p).map_err(|e| file_error(&e, None))?
    };
    let prior = match crane {
        None => Prior::table1(),
        Some(c) => {
            if let Ok(s) = c.cast::<PyString>().map(|s| s.to_string()) {
                if s.contains('\n') || s.contains('=') || s.trim_start().starts_with('[') {
                    crane_sim::experiment::parse_prior(&s, "<crane>").map_err(|e| file_error(&e, None))?
                } else {
                    crane_sim::experiment::load_prior(std::path::Path::new(&s))
                        .map_err(|e| file_error(&e, None))?
                }
            } else {
                let p: PathBuf = c.extract()?;
                crane_sim::experiment::load_prior(&p).map_err(|e| file_error(&e, None))?
            }
        }
    };
    let id = py.detach(|| crane_identify::identify(&data, &prior, &Options::default()));
    let out = PyDict::new(py);
    out.set_item("ok", id.ok())?;
    out.set_item("toml", id.toml(partial))?;
    out.set_item("summary", id.summary())?;
    out.set_item("failures", id.failures())?;
    out.set_item("result", serde_json::to_string(&id).map_err(|e| PyRuntimeError::new_err(e.to_string()))?)?;
    Ok(out)
}
