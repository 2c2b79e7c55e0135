//! Simulated sensor and motor faults (the `[faults]` section), applied between the simulated
//! crane and the controller: the controller sees faulty readings, the plant faulty motors.

use crane_control::Measurement;
use serde::Deserialize;

use crane_runtime::events::{Event, EventKind};
pub use crane_runtime::events::{MotorFault, MotorFaultKind, SensorFault, SensorFaultKind};

/// A sensor fault as written in a file.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFaultSpec {
    /// `"x"`, `"y"`, `"l"`, `"theta_x"` or `"theta_y"`.
    pub channel: Channel,
    /// What happens.
    pub kind: SensorFaultKind,
    /// When it starts \[s\].
    pub start: f64,
    /// How long it lasts \[s\]; default one sample for `nan`, `inf`, `spike`, for ever otherwise.
    pub duration: Option<f64>,
    /// Spike size [m or rad] or drift rate [m/s or rad/s].
    pub amount: Option<f64>,
}

/// A motor fault as written in a file.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorFaultSpec {
    /// `"x"`, `"y"` or `"l"`.
    pub motor: Motor,
    /// What happens.
    pub kind: MotorFaultKind,
    /// When it starts \[s\].
    pub start: f64,
    /// The lowered command limit for `kind = "limit"`, in the drive's unit.
    pub limit: Option<f64>,
}

/// A measurement channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    /// Trolley x.
    X,
    /// Trolley y.
    Y,
    /// Rope length.
    L,
    /// Swing θx.
    ThetaX,
    /// Swing θy.
    ThetaY,
}

/// A motor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motor {
    /// Travelling.
    X,
    /// Traversing.
    Y,
    /// Hoisting.
    L,
}

/// The `[faults]` section.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultsSection {
    /// Sensor faults.
    #[serde(default)]
    pub sensor: Vec<SensorFaultSpec>,
    /// Motor faults.
    #[serde(default)]
    pub motor: Vec<MotorFaultSpec>,
}

/// The faults of an experiment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Sensor faults.
    pub sensor: Vec<SensorFault>,
    /// Motor faults.
    pub motor: Vec<MotorFault>,
}

impl Faults {
    /// Validates a `[faults]` section; errors are `(key, message)`.
    pub(crate) fn from_section(s: &FaultsSection, ts: f64) -> Result<Self, (String, String)> {
        let mut out = Faults::default();
        for (i, f) in s.sensor.iter().enumerate() {
            let key = |k: &str| format!("faults.sensor[{i}].{k}");
            if !(f.start.is_finite() && f.start >= 0.0) {
                return Err((key("start"), format!("{} is invalid: must be finite and >= 0 s", f.start)));
            }
            let one_sample =
                matches!(f.kind, SensorFaultKind::Nan | SensorFaultKind::Inf | SensorFaultKind::Spike);
            let duration = f.duration.unwrap_or(if one_sample { ts } else { f64::INFINITY });
            if duration.is_nan() || duration <= 0.0 {
                return Err((key("duration"), format!("{duration} is invalid: must be > 0 s")));
            }
            let amount = f.amount.unwrap_or(0.0);
            if !amount.is_finite() || amount.abs() > 1e3 {
                return Err((
                    key("amount"),
                    format!("{amount} is invalid: must be finite, |amount| <= 1000"),
                ));
            }
            if matches!(f.kind, SensorFaultKind::Spike | SensorFaultKind::Drift) && f.amount.is_none() {
                return Err((key("amount"), "a spike or a drift needs an amount".into()));
            }
            out.sensor.push(SensorFault {
                channel: f.channel as usize,
                kind: f.kind,
                start: f.start,
                end: f.start + duration,
                amount,
            });
        }
        for (i, f) in s.motor.iter().enumerate() {
            let key = |k: &str| format!("faults.motor[{i}].{k}");
            if !(f.start.is_finite() && f.start >= 0.0) {
                return Err((key("start"), format!("{} is invalid: must be finite and >= 0 s", f.start)));
            }
            let limit = match (f.kind, f.limit) {
                (MotorFaultKind::Dead, None) => 0.0,
                (MotorFaultKind::Dead, Some(_)) => {
                    return Err((key("limit"), "a dead motor has no limit".into()))
                }
                (MotorFaultKind::Limit, Some(l)) if l.is_finite() && l >= 0.0 => l,
                (MotorFaultKind::Limit, v) => {
                    return Err((
                        key("limit"),
                        format!("{v:?} is invalid: a limit >= 0 (the drive's unit) is needed"),
                    ))
                }
            };
            out.motor.push(MotorFault { motor: f.motor as usize, kind: f.kind, start: f.start, limit });
        }
        Ok(out)
    }

    /// When the first fault starts, if any \[s\].
    pub fn first_start(&self) -> Option<f64> {
        self.sensor.iter().map(|f| f.start).chain(self.motor.iter().map(|f| f.start)).reduce(f64::min)
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.sensor.is_empty() && self.motor.is_empty()
    }
}

/// Applies the sensor faults over time; remembers what a frozen or lost channel repeats.
#[derive(Clone, Debug)]
pub(crate) struct FaultInjector {
    faults: Faults,
    held: [Option<f64>; 5],
    last: [f64; 5],
}

impl FaultInjector {
    /// An injector for `faults`.
    pub fn new(faults: Faults) -> Self {
        FaultInjector { faults, held: [None; 5], last: [0.0; 5] }
    }

    /// The faulty measurement at time `t`.
    pub fn measurement(&mut self, t: f64, m: Measurement) -> Measurement {
        let mut y = m.to_array();
        let mut stale = m.stale;
        let eps = 1e-9;
        for f in &self.faults.sensor {
            let c = f.channel;
            if t + eps < f.start || t + eps >= f.end {
                if f.kind == SensorFaultKind::Frozen {
                    self.held[c] = None;
                }
                continue;
            }
            match f.kind {
                SensorFaultKind::Nan => y[c] = f64::NAN,
                SensorFaultKind::Inf => y[c] = f64::INFINITY,
                SensorFaultKind::Spike => y[c] += f.amount,
                SensorFaultKind::Drift => y[c] += f.amount * (t - f.start),
                SensorFaultKind::Frozen => {
                    y[c] = *self.held[c].get_or_insert(y[c]);
                }
                SensorFaultKind::Lost => {
                    y[c] = self.last[c];
                    stale |= 1 << c;
                }
            }
        }
        self.last = y;
        let mut out = Measurement::from_array(y);
        out.stale = stale;
        out
    }

    /// The commands that reach the drives at time `t`.
    pub fn command(&self, t: f64, mut u: [f64; 3]) -> [f64; 3] {
        for f in &self.faults.motor {
            if t + 1e-9 >= f.start {
                u[f.motor] = u[f.motor].clamp(-f.limit, f.limit);
            }
        }
        u
    }

    /// Events for the faults that start in the sample at `t`.
    pub fn starting(&self, t: f64, ts: f64, out: &mut Vec<Event>) {
        let starts = |s: f64| s <= t + 1e-9 && s > t - ts + 1e-9;
        for f in &self.faults.sensor {
            if starts(f.start) {
                out.push(Event { t, kind: EventKind::SensorFaultInjected(*f) });
            }
        }
        for f in &self.faults.motor {
            if starts(f.start) {
                out.push(Event { t, kind: EventKind::MotorFaultInjected(*f) });
            }
        }
    }
}
