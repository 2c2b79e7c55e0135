//! The values that cross the loop, with named fields in SI units: a [`PyMeasurement`] (what the
//! encoders read), a [`PyCommand`] (what the drives are told) and a [`PyState`] (the true state
//! of a simulated crane). Each also reads as a sequence and as a NumPy array (`numpy.asarray`),
//! and each is taken from any sequence of its length (a list, a tuple, a NumPy array).

use crane_control::Measurement;
use crane_model::State;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

fn array<'py>(
    py: Python<'py>,
    values: &[f64],
    dtype: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let t = PyTuple::new(py, values)?;
    match dtype {
        Some(d) => np.call_method1("asarray", (t, d)),
        None => np.call_method1("asarray", (t, "float64")),
    }
}

fn sequence<const N: usize>(v: &Bound<'_, PyAny>, what: &str, names: &str) -> PyResult<[f64; N]> {
    // A NumPy array gives its numbers fastest as a list of floats.
    let listed;
    let v = if !v.is_instance_of::<pyo3::types::PyList>() && v.hasattr(pyo3::intern!(v.py(), "tolist"))? {
        listed = v.call_method0(pyo3::intern!(v.py(), "tolist"))?;
        &listed
    } else {
        v
    };
    let items: Vec<f64> = v.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: give {N} numbers ({names}) as a sequence or NumPy array, not a {}",
            v.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    })?;
    items.try_into().map_err(|v: Vec<f64>| {
        PyValueError::new_err(format!("{what}: {} numbers given, {N} needed ({names})", v.len()))
    })
}

/// A hash of values compared by their bits (FNV-1a).
fn hash_bits(values: &[f64], extra: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in values.iter().map(|v| v.to_bits()).chain([extra]) {
        h = (h ^ b).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// What the encoders read at a sample: trolley `x`, `y` and rope `l` [m], swing `theta_x`,
/// `theta_y` [rad], and `stale`, a bit per channel (`x, y, l, θx, θy`) whose reading was lost and
/// repeats the last one.
#[pyclass(module = "cranestack._native", name = "Measurement", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PyMeasurement(pub Measurement);

#[pymethods]
impl PyMeasurement {
    #[new]
    #[pyo3(signature = (x, y, l, theta_x, theta_y, stale=0))]
    fn new(x: f64, y: f64, l: f64, theta_x: f64, theta_y: f64, stale: u8) -> Self {
        PyMeasurement(Measurement { x, y, l, theta_x, theta_y, stale })
    }
    /// Trolley position along the rails [m].
    #[getter]
    fn x(&self) -> f64 {
        self.0.x
    }
    /// Trolley position along the bridge [m].
    #[getter]
    fn y(&self) -> f64 {
        self.0.y
    }
    /// Rope length [m].
    #[getter]
    fn l(&self) -> f64 {
        self.0.l
    }
    /// Swing angle θx [rad].
    #[getter]
    fn theta_x(&self) -> f64 {
        self.0.theta_x
    }
    /// Swing angle θy [rad].
    #[getter]
    fn theta_y(&self) -> f64 {
        self.0.theta_y
    }
    /// Bit i set: channel i (x, y, l, θx, θy) is stale (its sample was lost).
    #[getter]
    fn stale(&self) -> u8 {
        self.0.stale
    }
    fn __len__(&self) -> usize {
        5
    }
    fn __getitem__(&self, i: isize) -> PyResult<f64> {
        let a = self.0.to_array();
        let j = if i < 0 { i + 5 } else { i };
        a.get(j as usize)
            .copied()
            .ok_or_else(|| pyo3::exceptions::PyIndexError::new_err("a measurement has 5 values"))
    }
    #[pyo3(signature = (dtype=None, copy=None))]
    fn __array__<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<&Bound<'py, PyAny>>,
        copy: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let _ = copy;
        array(py, &self.0.to_array(), dtype)
    }
    /// `[x, y, l, theta_x, theta_y]`.
    fn tolist(&self) -> Vec<f64> {
        self.0.to_array().to_vec()
    }
    fn __repr__(&self) -> String {
        let m = &self.0;
        format!(
            "Measurement(x={}, y={}, l={}, theta_x={}, theta_y={}, stale={})",
            m.x, m.y, m.l, m.theta_x, m.theta_y, m.stale
        )
    }
    fn __hash__(&self) -> u64 {
        hash_bits(&self.0.to_array(), self.0.stale as u64)
    }
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyMeasurement>().is_ok_and(|o| {
            let o = o.get().0;
            o.to_array().map(f64::to_bits) == self.0.to_array().map(f64::to_bits) && o.stale == self.0.stale
        })
    }
}

/// A measurement from what Python gave: a [`PyMeasurement`] or five numbers.
pub fn measurement(v: &Bound<'_, PyAny>, stale: Option<i64>) -> PyResult<Measurement> {
    let mut m = match v.cast::<PyMeasurement>() {
        Ok(m) => m.get().0,
        Err(_) => {
            Measurement::from_array(sequence::<5>(v, "measurement", "x, y, l [m], theta_x, theta_y [rad]")?)
        }
    };
    if let Some(s) = stale {
        if !(0..32).contains(&s) {
            return Err(PyValueError::new_err(format!(
                "stale = {s}: a bit per channel (x, y, l, θx, θy), in [0, 31]"
            )));
        }
        m.stale = s as u8;
    }
    Ok(m)
}

/// The commands `(x, y, l)` to hold over the next sample, each in its drive's unit (`V` on the
/// paper's rig, `N` for a force drive, `m/s` for a speed drive).
#[pyclass(module = "cranestack._native", name = "Command", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PyCommand(pub [f64; 3]);

#[pymethods]
impl PyCommand {
    #[new]
    fn new(x: f64, y: f64, l: f64) -> Self {
        PyCommand([x, y, l])
    }
    /// The trolley drive along the rails.
    #[getter]
    fn x(&self) -> f64 {
        self.0[0]
    }
    /// The trolley drive along the bridge.
    #[getter]
    fn y(&self) -> f64 {
        self.0[1]
    }
    /// The hoist drive.
    #[getter]
    fn l(&self) -> f64 {
        self.0[2]
    }
    fn __len__(&self) -> usize {
        3
    }
    fn __getitem__(&self, i: isize) -> PyResult<f64> {
        let j = if i < 0 { i + 3 } else { i };
        self.0
            .get(j as usize)
            .copied()
            .ok_or_else(|| pyo3::exceptions::PyIndexError::new_err("a command has 3 values"))
    }
    #[pyo3(signature = (dtype=None, copy=None))]
    fn __array__<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<&Bound<'py, PyAny>>,
        copy: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let _ = copy;
        array(py, &self.0, dtype)
    }
    /// `[x, y, l]`.
    fn tolist(&self) -> Vec<f64> {
        self.0.to_vec()
    }
    fn __repr__(&self) -> String {
        format!("Command(x={}, y={}, l={})", self.0[0], self.0[1], self.0[2])
    }
    fn __hash__(&self) -> u64 {
        hash_bits(&self.0, 0)
    }
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyCommand>().is_ok_and(|o| o.get().0.map(f64::to_bits) == self.0.map(f64::to_bits))
    }
}

/// A command from what Python gave: a [`PyCommand`] or three numbers, finite.
pub fn command(v: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let c = match v.cast::<PyCommand>() {
        Ok(c) => c.get().0,
        Err(_) => sequence::<3>(v, "command", "x, y, l in the drives' units")?,
    };
    if c.iter().any(|u| !u.is_finite()) {
        return Err(PyValueError::new_err(format!("command {c:?}: every value must be finite")));
    }
    Ok(c)
}

const STATE_NAMES: [&str; 10] = ["x", "y", "l", "theta_x", "theta_y", "vx", "vy", "vl", "omega_x", "omega_y"];

/// The true state of a simulated crane: `x, y, l` [m], `theta_x, theta_y` [rad], their rates
/// `vx, vy, vl` [m/s] and `omega_x, omega_y` [rad/s] (the log's names).
#[pyclass(module = "cranestack._native", name = "State", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PyState(pub State);

impl PyState {
    fn values(&self) -> [f64; 10] {
        let s = &self.0;
        let mut a = [0.0; 10];
        a[..5].copy_from_slice(&s.q);
        a[5..].copy_from_slice(&s.v);
        a
    }
}

#[pymethods]
impl PyState {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (x, y, l, theta_x=0.0, theta_y=0.0, vx=0.0, vy=0.0, vl=0.0, omega_x=0.0, omega_y=0.0))]
    fn new(
        x: f64,
        y: f64,
        l: f64,
        theta_x: f64,
        theta_y: f64,
        vx: f64,
        vy: f64,
        vl: f64,
        omega_x: f64,
        omega_y: f64,
    ) -> Self {
        PyState(State { q: [x, y, l, theta_x, theta_y], v: [vx, vy, vl, omega_x, omega_y] })
    }
    /// Names of the ten values, in order.
    #[classattr]
    fn names() -> Vec<&'static str> {
        STATE_NAMES.to_vec()
    }
    /// Trolley position along the rails [m].
    #[getter]
    fn x(&self) -> f64 {
        self.0.q[0]
    }
    /// Trolley position along the bridge [m].
    #[getter]
    fn y(&self) -> f64 {
        self.0.q[1]
    }
    /// Rope length [m].
    #[getter]
    fn l(&self) -> f64 {
        self.0.q[2]
    }
    /// Swing angle θx [rad].
    #[getter]
    fn theta_x(&self) -> f64 {
        self.0.q[3]
    }
    /// Swing angle θy [rad].
    #[getter]
    fn theta_y(&self) -> f64 {
        self.0.q[4]
    }
    /// Trolley velocity along the rails [m/s].
    #[getter]
    fn vx(&self) -> f64 {
        self.0.v[0]
    }
    /// Trolley velocity along the bridge [m/s].
    #[getter]
    fn vy(&self) -> f64 {
        self.0.v[1]
    }
    /// Hoisting velocity (positive lowering) [m/s].
    #[getter]
    fn vl(&self) -> f64 {
        self.0.v[2]
    }
    /// Swing rate of θx [rad/s].
    #[getter]
    fn omega_x(&self) -> f64 {
        self.0.v[3]
    }
    /// Swing rate of θy [rad/s].
    #[getter]
    fn omega_y(&self) -> f64 {
        self.0.v[4]
    }
    /// The load's position in the rails' frame `(x, y, z)` [m], z up (negative below the trolley).
    #[getter]
    fn load_position(&self) -> (f64, f64, f64) {
        let p = self.0.load_position();
        (p[0], p[1], p[2])
    }
    fn __len__(&self) -> usize {
        10
    }
    fn __getitem__(&self, i: isize) -> PyResult<f64> {
        let j = if i < 0 { i + 10 } else { i };
        self.values()
            .get(j as usize)
            .copied()
            .ok_or_else(|| pyo3::exceptions::PyIndexError::new_err("a state has 10 values"))
    }
    #[pyo3(signature = (dtype=None, copy=None))]
    fn __array__<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<&Bound<'py, PyAny>>,
        copy: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let _ = copy;
        array(py, &self.values(), dtype)
    }
    /// The ten values in the order of `State.names`.
    fn tolist(&self) -> Vec<f64> {
        self.values().to_vec()
    }
    fn __repr__(&self) -> String {
        let parts: Vec<String> =
            STATE_NAMES.iter().zip(self.values()).map(|(n, v)| format!("{n}={v}")).collect();
        format!("State({})", parts.join(", "))
    }
}

/// A state from what Python gave: a [`PyState`] or ten numbers.
pub fn state(v: &Bound<'_, PyAny>) -> PyResult<State> {
    match v.cast::<PyState>() {
        Ok(s) => Ok(s.get().0),
        Err(_) => {
            let a = sequence::<10>(v, "truth", "x, y, l, theta_x, theta_y and their rates")?;
            let mut s = State::default();
            s.q.copy_from_slice(&a[..5]);
            s.v.copy_from_slice(&a[5..]);
            Ok(s)
        }
    }
}
