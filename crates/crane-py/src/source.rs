//! Where an experiment comes from in Python: a file, TOML text, an [`Experiment`] already read,
//! or keyword parameters alone, and the overrides laid over it. Every route ends in the one
//! parser and validator the `crane` command uses ([`crane_sim::experiment::parse`]), so a
//! Python user gets the same checks and the same messages, as an [`ExperimentError`]
//! (a `ValueError`) naming the file, the line where the text has one, the key and the range.

use std::path::PathBuf;

use crane_sim::experiment::{Purpose, SweepConfig};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

pyo3::create_exception!(
    cranestack,
    ExperimentError,
    PyValueError,
    "An experiment (a file, TOML text or keyword parameters) that cannot be run: `file`, `line`, `key` and `message` say where and why, as the `crane` command does."
);

/// Largest experiment text, as for a file the `crane` command reads.
const MAX_TEXT_BYTES: usize = 1 << 20;

/// A validated experiment and what it was made from.
#[pyclass(module = "cranestack._native", name = "Experiment", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyExperiment {
    pub exp: crane_sim::Experiment,
    pub sweep: Option<SweepConfig>,
    /// The TOML the experiment was parsed from (the overrides applied).
    pub text: String,
    /// The name errors give the source by.
    pub file: String,
    /// The text as a table, to lay more overrides over.
    pub table: toml::Table,
}

#[pymethods]
impl PyExperiment {
    /// The experiment's name (the file's stem, `experiment` for text).
    #[getter]
    fn name(&self) -> &str {
        &self.exp.name
    }
    /// The control method's name (`open_loop` for an `[open_loop]` schedule).
    #[getter]
    fn method(&self) -> &'static str {
        self.exp.method_name()
    }
    /// Sampling time `Ts` [s].
    #[getter]
    fn ts(&self) -> f64 {
        self.exp.ts()
    }
    /// The TOML text the experiment was read from, overrides applied: a file `crane run` reads.
    #[getter]
    fn toml(&self) -> &str {
        &self.text
    }
    /// Where it was read from, as errors name it.
    #[getter]
    fn source(&self) -> &str {
        &self.file
    }
    /// What works but is doubtful (a plan near the drives' limits, ...), each naming its key.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.exp.warnings.clone()
    }
    /// Each drive's command unit, `(x, y, l)`: `V`, `N` or `m/s`.
    #[getter]
    fn command_units(&self) -> (String, String, String) {
        let u = self.exp.description.crane.command_units();
        (u[0].to_string(), u[1].to_string(), u[2].to_string())
    }
    /// Each drive's command limit, `(x, y, l)`, in its unit.
    #[getter]
    fn command_limit(&self) -> (f64, f64, f64) {
        let l = self.exp.description.command_limit;
        (l[0], l[1], l[2])
    }
    /// Whether the file has a `[sweep]` section.
    #[getter]
    fn has_sweep(&self) -> bool {
        self.sweep.is_some()
    }
    /// What `crane check` prints of it: the crane, the limits, the plan.
    fn __repr__(&self) -> String {
        format!(
            "Experiment(name={:?}, method={:?}, ts={}, source={:?})",
            self.exp.name,
            self.method(),
            self.ts(),
            self.file
        )
    }
    fn __reduce__(&self, py: Python<'_>) -> PyResult<(Py<PyAny>, (String, String, String))> {
        let f = py.import("cranestack._native")?.getattr("_experiment_from_text")?;
        Ok((f.unbind(), (self.text.clone(), self.file.clone(), self.exp.name.clone())))
    }
}

/// Rebuilds a pickled experiment (Dask ships them to its workers this way).
#[pyfunction]
pub fn _experiment_from_text(text: &str, file: &str, name: &str) -> PyResult<PyExperiment> {
    parse_text(text.to_string(), file.to_string(), name.to_string(), None)
}

/// The error of a file, as Python sees it.
pub fn file_error(e: &crane_runtime::FileError, overridden: Option<&[String]>) -> PyErr {
    let mut e = e.clone();
    if let Some(keys) = overridden {
        // The text was written anew from the table: its lines are not the user's.
        e.line = None;
        if let Some(k) = &e.key {
            if keys
                .iter()
                .any(|o| k == o || k.starts_with(&format!("{o}.")) || o.starts_with(&format!("{k}.")))
            {
                e.message = format!("{} (set by an override)", e.message);
            }
        }
    }
    Python::attach(|py| {
        let err = ExperimentError::new_err(e.to_string());
        let v = err.value(py);
        let _ = v.setattr("file", e.file.clone());
        let _ = v.setattr("line", e.line);
        let _ = v.setattr("key", e.key.clone());
        let _ = v.setattr("message", e.message.clone());
        err
    })
}

fn experiment_error(file: &str, key: Option<&str>, message: String) -> PyErr {
    let mut e = crane_runtime::FileError::new(file, message);
    e.key = key.map(str::to_string);
    file_error(&e, None)
}

/// Parses `text` (overrides, when any, already laid into it) by the `crane` command's parser.
fn parse_text(
    text: String,
    file: String,
    name: String,
    overridden: Option<&[String]>,
) -> PyResult<PyExperiment> {
    parse_for(text, file, name, overridden, Purpose::Run)
}

fn parse_for(
    text: String,
    file: String,
    name: String,
    overridden: Option<&[String]>,
    purpose: Purpose,
) -> PyResult<PyExperiment> {
    if text.len() > MAX_TEXT_BYTES {
        return Err(experiment_error(
            &file,
            None,
            format!("larger than {MAX_TEXT_BYTES} bytes: not an experiment"),
        ));
    }
    let loaded =
        crane_sim::experiment::parse(&text, &file, &name, purpose).map_err(|e| file_error(&e, overridden))?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| experiment_error(&file, None, format!("not TOML: {e}")))?;
    Ok(PyExperiment { exp: loaded.experiment, sweep: loaded.sweep, text, file, table })
}

/// A Python value as a TOML value; `key` names it in errors.
fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    let bad = |what: &str| {
        PyTypeError::new_err(format!(
            "override `{key}`: {what} is not a TOML value (give a bool, int, float, str, list or dict)"
        ))
    };
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        let n: i64 = v.extract().map_err(|_| bad("an integer beyond 64 bits"))?;
        return Ok(toml::Value::Integer(n));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_string()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String = k.extract().map_err(|_| bad("a dict with a key that is not a str"))?;
            let sub = format!("{key}.{k}");
            t.insert(k, to_toml(&x, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() || v.hasattr("tolist")? {
        // A NumPy array or scalar through its `tolist()`, then as a list.
        let v = if v.hasattr("tolist")? { v.call_method0("tolist")? } else { v.clone() };
        if !(v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>()) {
            return to_toml(&v, key);
        }
        let mut a = Vec::new();
        for (i, x) in v.try_iter()?.enumerate() {
            a.push(to_toml(&x?, &format!("{key}[{i}]"))?);
        }
        return Ok(toml::Value::Array(a));
    }
    Err(bad(&format!("a {}", v.get_type().name()?)))
}

/// Lays `value` at the dotted `key` into `table`: a table merges key by key into a table, any
/// other value replaces.
fn lay(table: &mut toml::Table, key: &str, value: toml::Value) -> PyResult<()> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(PyValueError::new_err(format!("override `{key}`: an empty part in the dotted key")));
    }
    let mut t = table;
    for (i, p) in parts.iter().enumerate() {
        if i + 1 == parts.len() {
            match (t.get_mut(*p), value) {
                (Some(toml::Value::Table(old)), toml::Value::Table(new)) => {
                    for (k, v) in new {
                        lay(old, &k, v)?;
                    }
                }
                (_, value) => {
                    t.insert(p.to_string(), value);
                }
            }
            return Ok(());
        }
        let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(sub) => sub,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "override `{key}`: `{}` is a value, not a section",
                    parts[..=i].join(".")
                )))
            }
        };
    }
    Ok(())
}

/// The overrides as dotted keys and TOML values: a keyword `plant__x__mass=…` or a dict key
/// `"plant.x.mass"` is the key `plant.x.mass`; a dict value is a section.
fn overrides(kw: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, toml::Value)>> {
    let mut out = Vec::new();
    if let Some(kw) = kw {
        for (k, v) in kw.iter() {
            let k: String = k.extract()?;
            let key = k.replace("__", ".");
            let value = to_toml(&v, &key)?;
            out.push((key, value));
        }
    }
    Ok(out)
}

fn read_file(path: PathBuf) -> PyResult<(String, String, String)> {
    let file = path.display().to_string();
    let bytes = crane_runtime::files::read_bytes(&path, MAX_TEXT_BYTES as u64, "an experiment file")
        .map_err(|e| file_error(&e, None))?;
    let text = String::from_utf8(bytes)
        .map_err(|e| experiment_error(&file, None, format!("not UTF-8 text: {e}")))?;
    let name =
        path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "experiment".into());
    Ok((text, file, name))
}

/// Resolves what a Python call was given into a validated experiment: `source` a path
/// (`str` or `os.PathLike`), TOML text (a `str` with a newline, `=` or `[`), an [`PyExperiment`],
/// or `None` (the keywords alone describe it); `method` the control method; `kw` overrides.
pub fn resolve(
    source: Option<&Bound<'_, PyAny>>,
    method: Option<&str>,
    kw: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyExperiment> {
    resolve_for(source, method, kw, Purpose::Run)
}

/// [`resolve`] for a purpose: [`Purpose::Design`] leaves the gains it replaces unchecked.
pub fn resolve_for(
    source: Option<&Bound<'_, PyAny>>,
    method: Option<&str>,
    kw: Option<&Bound<'_, PyDict>>,
    purpose: Purpose,
) -> PyResult<PyExperiment> {
    let e = resolve_file(source, overrides(kw)?, purpose)?;
    match method {
        Some(m) => with_method(e, m),
        None => Ok(e),
    }
}

/// The experiment under another method, as `--method` gives it: the file's `scenario` or
/// `method` replaced.
fn with_method(mut e: PyExperiment, m: &str) -> PyResult<PyExperiment> {
    e.exp = e.exp.with_method(m).map_err(|msg| experiment_error(&e.file, Some("controller.method"), msg))?;
    let c = e.table.entry("controller").or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(c) = c {
        c.remove("scenario");
        c.insert("method".into(), toml::Value::String(m.into()));
    }
    e.text = toml::to_string(&e.table).map_err(|x| PyValueError::new_err(x.to_string()))?;
    Ok(e)
}

fn resolve_file(
    source: Option<&Bound<'_, PyAny>>,
    over: Vec<(String, toml::Value)>,
    purpose: Purpose,
) -> PyResult<PyExperiment> {
    let (text, file, name, base) = match source {
        None => (String::new(), "<keywords>".to_string(), "experiment".to_string(), None),
        Some(s) => {
            if let Ok(e) = s.cast::<PyExperiment>() {
                let e = e.get();
                if over.is_empty() && purpose == Purpose::Run {
                    return Ok(e.clone());
                }
                (String::new(), e.file.clone(), e.exp.name.clone(), Some(e.table.clone()))
            } else if let Ok(text) = s.cast::<PyString>() {
                let text = text.to_string();
                let text = text.as_str();
                if text.contains('\n') || text.contains('=') || text.trim_start().starts_with('[') {
                    (text.to_string(), "<text>".to_string(), "experiment".to_string(), None)
                } else {
                    let (t, f, n) = read_file(PathBuf::from(text))?;
                    (t, f, n, None)
                }
            } else if s.hasattr("__fspath__")? {
                let p: PathBuf = s.extract()?;
                let (t, f, n) = read_file(p)?;
                (t, f, n, None)
            } else {
                return Err(PyTypeError::new_err(format!(
                    "an experiment is a path, TOML text or an Experiment, not a {}",
                    s.get_type().name()?
                )));
            }
        }
    };
    if over.is_empty() && base.is_none() {
        return parse_for(text, file, name, None, purpose);
    }
    let mut table = match base {
        Some(t) => t,
        None => toml::from_str(&text).map_err(|_| {
            // Not TOML: the parser says where, as for a file.
            match crane_sim::experiment::parse(&text, &file, &name, Purpose::Run) {
                Err(e) => file_error(&e, None),
                Ok(_) => experiment_error(&file, None, "not TOML".into()),
            }
        })?,
    };
    let keys: Vec<String> = over.iter().map(|(k, _)| k.clone()).collect();
    for (k, v) in over {
        lay(&mut table, &k, v)?;
    }
    let text = toml::to_string(&table).map_err(|e| PyValueError::new_err(format!("the overrides: {e}")))?;
    if keys.is_empty() {
        return parse_for(text, file, name, None, purpose);
    }
    let file = format!("{file} (with overrides {})", keys.join(", "));
    parse_for(text, file, name, Some(&keys), purpose)
}

/// Reads an experiment: a path, TOML text, or keywords alone, overrides laid over it.
#[pyfunction(name = "experiment")]
#[pyo3(signature = (source=None, method=None, **overrides))]
pub fn read_experiment(
    source: Option<&Bound<'_, PyAny>>,
    method: Option<&str>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyExperiment> {
    resolve(source, method, overrides)
}
