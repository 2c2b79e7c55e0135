//! The simulated crane behind the I/O seam: the nonlinear plant, its encoders and the injected
//! faults. The controller sees only what the encoders read; [`CraneIo::truth`] gives the log the
//! true state beside it.

use crane_control::Measurement;
use crane_model::{Plant, PlantConfig, PlantState, SensorConfig, Sensors, State};
use crane_runtime::events::{Event, EventKind};
use crane_runtime::{CraneIo, RunError};

use crate::experiment::Experiment;
use crate::faults::{FaultInjector, Faults};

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
    /// A crane `plant` with encoders `sensors` and `faults`, starting in `initial`, sampled every
    /// `ts` \[s\].
    pub fn new(
        plant: PlantConfig,
        sensors: SensorConfig,
        faults: Faults,
        initial: State,
        ts: f64,
    ) -> Result<Self, RunError> {
        let e = |m: &dyn std::fmt::Display| RunError(m.to_string());
        let sensors = Sensors::new(sensors, &plant.params).map_err(|x| e(&x))?;
        let plant = Plant::new(plant).map_err(|x| e(&x))?;
        let state = plant.initial_state(initial).map_err(|x| e(&x))?;
        Ok(SimulatedCrane {
            plant,
            state,
            sensors,
            injector: FaultInjector::new(faults),
            ts,
            events: Vec::new(),
        })
    }

    /// The crane, encoders, faults and initial state of an experiment.
    pub fn of(exp: &Experiment) -> Result<Self, RunError> {
        Self::new(exp.plant, exp.sensors, exp.faults.clone(), exp.initial, exp.ts())
    }
}

impl CraneIo for SimulatedCrane {
    fn read(&mut self, t: f64) -> Result<Measurement, RunError> {
        self.injector.starting(t, self.ts, &mut self.events);
        Ok(self.injector.measurement(t, Measurement::from_array(self.sensors.read(&self.state.state))))
    }

    fn write(&mut self, t: f64, command: [f64; 3], ts: f64) -> Result<(), RunError> {
        let report = self.plant.step(&mut self.state, self.injector.command(t, command), ts);
        for (axis, hit) in report.end_stop.iter().enumerate() {
            if let Some((upper, speed)) = *hit {
                self.events.push(Event { t: t + ts, kind: EventKind::EndStop { axis, upper, speed } });
            }
        }
        if !self.state.state.is_finite() {
            return Err(RunError(format!("the simulated crane diverged at t = {:.2} s", t + ts)));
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
