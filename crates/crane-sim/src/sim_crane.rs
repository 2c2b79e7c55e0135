//! The simulated crane behind the I/O seam: the nonlinear plant, its encoders and the injected
//! faults. The controller sees only what the encoders read; [`CraneIo::truth`] gives the log the
//! true state beside it.

use crane_control::Measurement;
use crane_model::{Plant, PlantState, Sensors, State};

use crate::events::{Event, EventKind};
use crate::experiment::Experiment;
use crate::faults::FaultInjector;
use crate::io::{CraneIo, IoError};

/// Plant, sensors and fault injection: one [`CraneIo`].
#[derive(Clone, Debug)]
pub struct SimulatedCrane {
    plant: Plant,
    state: PlantState,
    sensors: Sensors,
    injector: FaultInjector,
    ts: f64,
    events: Vec<Event>,
}

impl SimulatedCrane {
    /// The crane, encoders, faults and initial state of an experiment.
    pub fn new(exp: &Experiment) -> Result<Self, IoError> {
        let e = |m: &dyn std::fmt::Display| IoError(m.to_string());
        let plant = Plant::new(exp.plant).map_err(|x| e(&x))?;
        let state = plant.initial_state(exp.initial).map_err(|x| e(&x))?;
        let sensors = Sensors::new(exp.sensors, &exp.plant.params).map_err(|x| e(&x))?;
        Ok(SimulatedCrane {
            plant,
            state,
            sensors,
            injector: FaultInjector::new(exp.faults.clone()),
            ts: exp.ts,
            events: Vec::new(),
        })
    }
}

impl CraneIo for SimulatedCrane {
    fn read(&mut self, t: f64) -> Result<Measurement, IoError> {
        self.injector.starting(t, self.ts, &mut self.events);
        Ok(self.injector.measurement(t, Measurement::from_array(self.sensors.read(&self.state.state))))
    }

    fn write(&mut self, t: f64, volts: [f64; 3], ts: f64) -> Result<(), IoError> {
        let report = self.plant.step(&mut self.state, self.injector.volts(t, volts), ts);
        for (axis, hit) in report.end_stop.iter().enumerate() {
            if let Some((upper, speed)) = *hit {
                self.events.push(Event { t: t + ts, kind: EventKind::EndStop { axis, upper, speed } });
            }
        }
        if !self.state.state.is_finite() {
            return Err(IoError(format!("the simulated crane diverged at t = {:.2} s", t + ts)));
        }
        Ok(())
    }

    fn drain_events(&mut self, out: &mut Vec<Event>) {
        out.append(&mut self.events);
    }

    fn truth(&self) -> Option<State> {
        Some(self.state.state)
    }
}
