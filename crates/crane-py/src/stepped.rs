//! A control stack and a simulated crane stepped one sample at a time from Python.
//!
//! [`PyController`] is the stack `crane run` builds for an experiment (any method, any crane),
//! stepped through the runtime's own loop ([`crane_runtime::stepper::Stepper`], resumed at each
//! sample) over an I/O whose measurement Python hands in: the same step, the same events, and
//! the same observers ([`Recorders`]), so a Python loop around it records what `crane run`
//! records. [`PyPlant`] is the simulated crane `crane run` drives ([`SimulatedCrane`]): the
//! nonlinear plant, its friction, encoders and injected faults.

use crane_control::method::StepOutput;
use crane_control::signals::Value;
use crane_control::Measurement;
use crane_methods::BoxedControl;
use crane_model::State;
use crane_runtime::events::Event;
use crane_runtime::observe::{End, Observer};
use crane_runtime::session::{Finish, Recorders};
use crane_runtime::stepper::Stepper;
use crane_runtime::{CraneIo, RunError, Session, VirtualClock};
use crane_sim::SimulatedCrane;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::runs::{result_dict, SimulationError};
use crate::source::{resolve, PyExperiment};
use crate::values::{self, PyCommand, PyMeasurement, PyState};

/// The I/O of a stack stepped from outside: the measurement (and, from a simulator, the truth
/// and its events) handed in, the command taken out.
#[derive(Default)]
struct Mailbox {
    measurement: Measurement,
    truth: Option<State>,
    events: Vec<Event>,
    command: [f64; 3],
}

impl CraneIo for Mailbox {
    fn read(&mut self, _t: f64) -> Result<Measurement, RunError> {
        Ok(self.measurement)
    }
    fn write(&mut self, _t: f64, command: [f64; 3], _ts: f64) -> Result<(), RunError> {
        self.command = command;
        Ok(())
    }
    fn drain_events(&mut self, out: &mut Vec<Event>) {
        out.append(&mut self.events);
    }
    fn truth(&self) -> Option<State> {
        self.truth
    }
}

fn stack(exp: &crane_sim::Experiment) -> PyResult<(BoxedControl, usize)> {
    crane_sim::run::control_of(exp).map_err(|e| SimulationError::new_err(format!("{}: {e}", exp.name)))
}

/// A control stack: one method with its reference source and supervisor, as `crane run` builds
/// it for the experiment.
#[pyclass(module = "cranestack._native", name = "Controller", unsendable, subclass)]
pub struct PyController {
    exp: PyExperiment,
    control: BoxedControl,
    samples: usize,
    keep_log: bool,
    /// Driven by a live stick ([`crane_methods::manual`]).
    manual: bool,
    session: Session,
    recorders: Recorders,
    finish: Finish,
    io: Mailbox,
    k: u64,
    last: StepOutput,
}

impl PyController {
    fn build(exp: PyExperiment, keep_log: bool) -> PyResult<Self> {
        Self::build_with(exp, keep_log, false)
    }

    /// The stack, or with `manual` the method driven by a live stick ([`Self::set_stick`]) from
    /// the experiment's start, for as long as the experiment's duration (or a day).
    fn build_with(exp: PyExperiment, keep_log: bool, manual: bool) -> PyResult<Self> {
        let (control, samples) = if manual {
            let e = &exp.exp;
            let crane_sim::Drive::ClosedLoop(plan) = &e.drive else {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "{}: an [open_loop] experiment has no controller to drive by hand",
                    e.name
                )));
            };
            let c = crane_methods::manual(e.method, &e.description, plan.start(), e.operator, e.supervisor)
                .map_err(|m| SimulationError::new_err(format!("{}: {m}", e.name)))?;
            let n = e.duration.map_or(8_640_000, |d| (d / e.ts()).round() as usize);
            (c, n)
        } else {
            stack(&exp.exp)?
        };
        let mut session = crane_sim::run::session_of(&exp.exp, samples, keep_log);
        if manual {
            // An operator's run: no planned moves, it lasts its time.
            session.moves.clear();
            session.until_finished = false;
            session.expected_samples = samples.min(1 << 16);
        }
        Ok(PyController {
            recorders: Recorders::new(&session),
            session,
            exp,
            control,
            samples,
            keep_log,
            manual,
            finish: Finish::default(),
            io: Mailbox::default(),
            k: 0,
            last: StepOutput::default(),
        })
    }

    /// One sample of the runtime's loop over the mailbox, shown to the records.
    fn advance(&mut self) -> Result<(), RunError> {
        let ts = self.session.ts;
        let mut clock = VirtualClock;
        let mut stepper =
            Stepper::new(self.control.as_mut(), &mut self.io, &mut clock, ts, self.session.drives)
                .resumed_at(self.k);
        let r = stepper.step()?;
        self.finish.record(&r, ts);
        self.recorders.record(&r);
        self.last = r.out;
        self.k += 1;
        Ok(())
    }

    fn end(&self, truth: Option<&Bound<'_, PyAny>>) -> PyResult<End> {
        let truth = match truth {
            None => None,
            Some(t) => match t.cast::<PyPlant>() {
                Ok(p) => Some(p.borrow().crane.truth().unwrap_or_default()),
                Err(_) => Some(values::state(t)?),
            },
        };
        Ok(End { t: self.k as f64 * self.session.ts, truth })
    }
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (experiment=None, *, method=None, log=false, manual=false, **overrides))]
    fn new(
        experiment: Option<&Bound<'_, PyAny>>,
        method: Option<&str>,
        log: bool,
        manual: bool,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        Self::build_with(resolve(experiment, method, overrides)?, log, manual)
    }

    /// Manual operation (a `Controller` made with `manual=True`): the operator's stick `(x, y,
    /// l)`, each a fraction in [-1, 1] of its axis' speed limit (`l` positive lowers), and
    /// whether sway suppression acts on it (the switch takes effect once the trolleys are at
    /// rest). Held until the next call.
    #[pyo3(signature = (stick, suppression=true))]
    fn set_stick(&mut self, stick: &Bound<'_, PyAny>, suppression: bool) -> PyResult<()> {
        if !self.manual {
            return Err(pyo3::exceptions::PyValueError::new_err(
                "set_stick: this Controller follows its plan; make it with manual=True to drive it by a stick",
            ));
        }
        let s: Vec<f64> = stick.extract().map_err(|_| {
            pyo3::exceptions::PyValueError::new_err("stick: give three numbers (x, y, l), each in [-1, 1]")
        })?;
        let s: [f64; 3] = s.try_into().map_err(|v: Vec<f64>| {
            pyo3::exceptions::PyValueError::new_err(format!(
                "stick: {} numbers given, 3 needed (x, y, l)",
                v.len()
            ))
        })?;
        if let Some(bad) = s.iter().find(|v| !(v.is_finite() && v.abs() <= 1.0)) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "stick: {bad} is out of range: each axis in [-1, 1], a fraction of its speed limit"
            )));
        }
        self.control.set_stick(s, suppression);
        Ok(())
    }

    /// One sample: the measurement in (a `Measurement` or five numbers `x, y, l` [m],
    /// `theta_x, theta_y` [rad]), the command out, in each drive's unit. `truth` is the true
    /// state where it is known (a `State`, ten numbers, or the `Plant` itself, whose events then
    /// reach this stack's records too): the metrics then score the load, not the encoders.
    /// `stale` marks channels whose reading was lost (a bit each, `x, y, l, θx, θy`).
    #[pyo3(signature = (measurement, truth=None, stale=None))]
    fn step(
        &mut self,
        measurement: &Bound<'_, PyAny>,
        truth: Option<&Bound<'_, PyAny>>,
        stale: Option<i64>,
    ) -> PyResult<PyCommand> {
        self.io.measurement = values::measurement(measurement, stale)?;
        self.io.truth = None;
        if let Some(t) = truth {
            match t.cast::<PyPlant>() {
                Ok(p) => {
                    let mut p = p.borrow_mut();
                    self.io.truth = p.crane.truth();
                    let from = p.handed;
                    self.io.events.extend_from_slice(&p.events[from..]);
                    p.handed = p.events.len();
                }
                Err(_) => self.io.truth = Some(values::state(t)?),
            }
        }
        self.advance().map_err(|e| SimulationError::new_err(e.0))?;
        Ok(PyCommand(self.last.command))
    }

    /// Whether the run `crane run` makes of this experiment would be over before the next sample:
    /// the plan done (or a controlled stop held for 3 s), or the sample budget spent.
    #[getter]
    fn done(&self) -> bool {
        self.k as usize >= self.samples
            || (self.session.until_finished && self.finish.done(self.k, self.control.as_ref()))
    }

    /// Whether the stack has nothing more to do: its plan done, or a stop complete.
    #[getter]
    fn finished(&self) -> bool {
        self.control.finished()
    }

    /// Samples stepped so far.
    #[getter]
    fn k(&self) -> u64 {
        self.k
    }

    /// Time of the next sample, `k·Ts` [s].
    #[getter]
    fn t(&self) -> f64 {
        self.k as f64 * self.session.ts
    }

    /// Sampling time `Ts` [s].
    #[getter]
    fn ts(&self) -> f64 {
        self.session.ts
    }

    /// The most samples a run of this experiment takes.
    #[getter]
    fn max_samples(&self) -> usize {
        self.samples
    }

    /// The method's name.
    #[getter]
    fn method(&self) -> &'static str {
        self.exp.exp.method_name()
    }

    /// The experiment it was built from.
    #[getter]
    fn experiment(&self) -> PyExperiment {
        self.exp.clone()
    }

    /// Each drive's command unit `(x, y, l)`.
    #[getter]
    fn command_units(&self) -> (String, String, String) {
        let u = self.exp.exp.description.crane.command_units();
        (u[0].to_string(), u[1].to_string(), u[2].to_string())
    }

    /// The phase of the motion at the last sample (`idle`, `accelerating`, ...).
    #[getter]
    fn zone(&self) -> &'static str {
        self.last.zone.name()
    }

    /// The current move, from 1 (0 before the first).
    #[getter]
    fn move_index(&self) -> usize {
        self.last.move_index.map_or(0, |i| i + 1)
    }

    /// The latched fault, or `None`: a dict with `kind`, `channel` (`x, y, l, theta_x,
    /// theta_y`), `sample`, `t` [s], `value` (SI) and `text`.
    #[getter]
    fn fault<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(f) = self.last.fault else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("kind", f.kind.name())?;
        d.set_item("channel", ["x", "y", "l", "theta_x", "theta_y"].get(f.channel).copied().unwrap_or("-"))?;
        d.set_item("sample", f.sample)?;
        d.set_item("t", f.sample as f64 * self.session.ts)?;
        d.set_item("value", f.value)?;
        d.set_item("text", f.to_string())?;
        Ok(Some(d))
    }

    /// The stack's own signals at the last sample (the log's method columns: references,
    /// estimates, feedforward, ...), by name, in SI units.
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let mut err = None;
        self.control.visit(&mut |s, v| {
            let r = match v {
                Value::Real(x) => d.set_item(s.name, x),
                Value::Int(n) => d.set_item(s.name, n),
                Value::Text(t) => d.set_item(s.name, t),
            };
            if let Err(e) = r {
                err.get_or_insert(e);
            }
        });
        err.map_or(Ok(d), Err)
    }

    /// The stack's signals: `(name, unit, description)` of each key of `telemetry()`.
    fn signals(&self) -> Vec<(String, String, String)> {
        let mut out = Vec::new();
        self.control.visit(&mut |s, _| out.push((s.name.to_string(), s.unit.to_string(), s.doc.to_string())));
        out
    }

    /// Asks for a controlled stop (an operator's stop): the references brake and the crane is
    /// held at rest; `fault` then reads `stop_requested`.
    fn request_stop(&mut self) {
        self.control.request_stop();
    }

    /// Starts again from the experiment's beginning: a fresh stack, records and sample count.
    fn reset(&mut self) -> PyResult<()> {
        *self = Self::build_with(self.exp.clone(), self.keep_log, self.manual)?;
        Ok(())
    }

    /// Gives the stack new moves and starts it on them: `moves` as in a file's
    /// `[[trajectory.moves]]` (dicts with `to = [x, y]` [m] and optionally `rope_lift`,
    /// `rope_end` [m], `dwell` [s], ...), from `start = [x, y, l]` [m] (default: the last
    /// measurement, or the experiment's start before any). The plan is checked against the
    /// workspace and the limits as a file's is; the records start again with it.
    #[pyo3(signature = (moves, start=None))]
    fn plan(&mut self, moves: &Bound<'_, PyAny>, start: Option<[f64; 3]>) -> PyResult<()> {
        let py = moves.py();
        let moves = PyList::new(py, moves.try_iter()?.collect::<PyResult<Vec<_>>>()?)?;
        let start = start.or_else(|| {
            (self.k > 0).then_some([self.io.measurement.x, self.io.measurement.y, self.io.measurement.l])
        });
        let traj = PyDict::new(py);
        if let Some(s) = start {
            traj.set_item("start", s.to_vec())?;
        } else if let Some(toml::Value::Table(t)) = self.exp.table.get("trajectory") {
            if let Some(toml::Value::Array(s)) = t.get("start") {
                let s: Vec<f64> = s
                    .iter()
                    .filter_map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                    .collect();
                traj.set_item("start", s)?;
            }
        }
        traj.set_item("moves", &moves)?;
        let mut base = self.exp.clone();
        base.table.remove("trajectory");
        base.table.remove("open_loop");
        let kw = PyDict::new(py);
        kw.set_item("trajectory", traj)?;
        let base = Bound::new(py, base)?;
        let exp = resolve(Some(base.as_any()), None, Some(&kw))?;
        *self = Self::build(exp, self.keep_log)?;
        Ok(())
    }

    /// The metrics of the samples so far, as `crane run` computes them (`metrics.json` as a
    /// dict, by the Python layer); `truth` the true state after the last sample where known (a
    /// `State` or the `Plant`), for the load's final position.
    #[pyo3(signature = (truth=None))]
    fn _result<'py>(
        &self,
        py: Python<'py>,
        truth: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let end = self.end(truth)?;
        let r = self.recorders.clone().finish_into_result(&end);
        result_dict(py, &self.exp.exp, &r)
    }

    /// Steps the stack over `measurements` (rows of five numbers) in Rust alone, with the same
    /// records as [`PyController::step`] and no Python between samples; the seconds it took.
    /// For the benchmark of the Python call's overhead (`crates/crane-py/bench`).
    fn _step_rust(&mut self, py: Python<'_>, measurements: Vec<[f64; 5]>) -> PyResult<f64> {
        let this = &mut *self;
        py.detach(|| {
            let started = std::time::Instant::now();
            for m in &measurements {
                this.io.measurement = Measurement::from_array(*m);
                this.io.truth = None;
                this.advance()?;
            }
            Ok(started.elapsed().as_secs_f64())
        })
        .map_err(|e: RunError| SimulationError::new_err(e.0))
    }

    fn __repr__(&self) -> String {
        format!("Controller(method={:?}, experiment={:?}, k={})", self.method(), self.exp.exp.name, self.k)
    }
}

/// The simulated crane of an experiment: the nonlinear plant, its friction and drives, the
/// encoders and the injected faults, as `crane run` simulates it.
#[pyclass(module = "cranestack._native", name = "Plant", unsendable, subclass)]
pub struct PyPlant {
    exp: PyExperiment,
    crane: SimulatedCrane,
    k: u64,
    measurement: Measurement,
    events: Vec<Event>,
    /// Events handed to a controller so far.
    handed: usize,
    /// Events returned by `events()` so far.
    seen: usize,
    failed: Option<String>,
}

impl PyPlant {
    fn build(exp: PyExperiment) -> PyResult<Self> {
        let mut crane = SimulatedCrane::of(&exp.exp)
            .map_err(|e| SimulationError::new_err(format!("{}: {e}", exp.exp.name)))?;
        let measurement = crane.read(0.0).map_err(|e| SimulationError::new_err(e.0))?;
        let mut events = Vec::new();
        crane.drain_events(&mut events);
        Ok(PyPlant { exp, crane, k: 0, measurement, events, handed: 0, seen: 0, failed: None })
    }
}

#[pymethods]
impl PyPlant {
    /// `method` is accepted and has no effect (the simulated crane is the same under every
    /// method), so that the keywords that build a `Controller` build its `Plant` too.
    #[new]
    #[pyo3(signature = (experiment=None, *, method=None, **overrides))]
    fn new(
        experiment: Option<&Bound<'_, PyAny>>,
        method: Option<&str>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        Self::build(resolve(experiment, method, overrides)?)
    }

    /// Holds `command` (a `Command` or three numbers, each in its drive's unit) over the next
    /// sample, advances by `Ts`, and returns what the encoders then read.
    fn step(&mut self, command: &Bound<'_, PyAny>) -> PyResult<PyMeasurement> {
        if let Some(why) = &self.failed {
            return Err(SimulationError::new_err(format!("the plant cannot go on: {why}; reset() it")));
        }
        let u = values::command(command)?;
        let ts = self.exp.exp.ts();
        let t = self.k as f64 * ts;
        if let Err(e) = self.crane.write(t, u, ts) {
            self.failed = Some(e.0.clone());
            return Err(SimulationError::new_err(e.0));
        }
        self.k += 1;
        self.measurement = self.crane.read(self.k as f64 * ts).map_err(|e| SimulationError::new_err(e.0))?;
        self.crane.drain_events(&mut self.events);
        Ok(PyMeasurement(self.measurement))
    }

    /// What the encoders read at the current sample.
    #[getter]
    fn measurement(&self) -> PyMeasurement {
        PyMeasurement(self.measurement)
    }

    /// The true state now.
    #[getter]
    fn state(&self) -> PyState {
        PyState(self.crane.truth().unwrap_or_default())
    }

    /// Samples stepped.
    #[getter]
    fn k(&self) -> u64 {
        self.k
    }

    /// Time now, `k·Ts` [s].
    #[getter]
    fn t(&self) -> f64 {
        self.k as f64 * self.exp.exp.ts()
    }

    /// Sampling time `Ts` [s]: each `step` holds its command this long.
    #[getter]
    fn ts(&self) -> f64 {
        self.exp.exp.ts()
    }

    /// Each drive's command unit `(x, y, l)`: `V`, `N` or `m/s`.
    #[getter]
    fn command_units(&self) -> (String, String, String) {
        let u = self.exp.exp.description.crane.command_units();
        (u[0].to_string(), u[1].to_string(), u[2].to_string())
    }

    /// The experiment it was built from.
    #[getter]
    fn experiment(&self) -> PyExperiment {
        self.exp.clone()
    }

    /// The events since the last call: `(t [s], kind, detail)` (injected faults starting, end
    /// stops hit).
    fn events(&mut self) -> Vec<(f64, &'static str, String)> {
        let new = crate::tables::events(&self.events[self.seen..]);
        self.seen = self.events.len();
        new
    }

    /// Back to the experiment's initial state at t = 0.
    fn reset(&mut self) -> PyResult<()> {
        *self = Self::build(self.exp.clone())?;
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!("Plant(experiment={:?}, t={})", self.exp.exp.name, self.t())
    }
}
