//! The live crane of `crane serve`: the file's simulated crane and its method, stepped one sample
//! at a time by the server's clock, driven by an operator's stick (manual mode: the method's own
//! manual mode, [`crane_methods::manual`], with [`crane_control::jog`] as its reference source) or
//! sent to a target (automatic mode: one planned move, [`crane_methods::supervised`], as
//! `crane run` plans one). Nothing here knows of the network: the server hands in requests and
//! reads [`Live::snapshot`]; the tests step it directly.

use crane_control::method::StepOutput;
use crane_control::planner::{design_move, Plan};
use crane_control::Measurement;
use crane_methods::BoxedControl;
use crane_model::{State, Workspace};
use crane_runtime::events::Event;
use crane_runtime::stepper::Stepper;
use crane_runtime::{CraneIo, VirtualClock};
use crane_sim::experiment::{Drive, Experiment};
use crane_sim::SimulatedCrane;
use serde_json::{json, Value as Json};

/// Samples without a stick message after which a deflected stick counts as released: the page
/// sends the stick while it is held, so a page that stops sending (a lost link, a closed tab)
/// lets the crane brake instead of driving on (a dead man's switch).
pub(crate) const STICK_HOLD_S: f64 = 0.5;

/// How long an automatic move dwells at its target before the stick takes over again \[s\].
const AUTO_DWELL_S: f64 = 1.0;

/// What the crane is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Mode {
    /// Jogged by the stick.
    Manual,
    /// On its way to (or dwelling at) `target` = `[x, y]` \[m\].
    Auto { target: [f64; 2] },
}

/// A request from the page that drives (the server checked who sent it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Request {
    /// The stick `[x, y, l]`, each a fraction in [-1, 1] of its axis' speed limit (`l`
    /// positive lowers the load).
    Stick([f64; 3]),
    /// Sway suppression on the operator's path on or off (from the next time the trolleys rest).
    Suppression(bool),
    /// An automatic move of the trolleys to `[x, y]` \[m\], the rope kept.
    Target([f64; 2]),
    /// A controlled stop: the references brake and the crane is held.
    Stop,
    /// The crane and its controller as the file starts them.
    Reset,
}

/// The live crane.
pub(crate) struct Live {
    exp: Experiment,
    crane: SimulatedCrane,
    control: BoxedControl,
    mode: Mode,
    /// Samples since the start (or the last reset): the crane's time is `k·Ts`.
    k: u64,
    stick: [f64; 3],
    /// Samples since the last stick message.
    stick_age: u64,
    suppression: bool,
    /// The operator asked for the stop that holds the crane (not a fault): a stick or a target
    /// may start it again.
    operator_stop: bool,
    last: StepOutput,
    measurement: Measurement,
    truth: State,
    /// Samples in a row the trolleys were measured slower than 5 % of their speed limit.
    still_samples: u32,
    events: Vec<(f64, String, String)>,
    /// Events since the start, for the page's list (the newest few are sent).
    event_count: u64,
}

/// The operator's room: where the jog keeps the trolleys' reference (and where targets may be).
pub(crate) fn room(exp: &Experiment) -> Workspace {
    crane_methods::manual_room(&exp.description)
}

impl Live {
    /// The live crane of `exp`, at its start. Refused, with the reason, for an `[open_loop]`
    /// file and for a method without a manual mode.
    pub(crate) fn new(exp: Experiment) -> Result<Self, String> {
        // A crane with a load cell weighs its load before it starts: every stack built from here
        // on (the stick's, an automatic move's, a reset's) is for the weighed load.
        let exp = exp.weighed().into_owned();
        let Drive::ClosedLoop(plan) = &exp.drive else {
            return Err(format!("{}: an [open_loop] experiment has no controller to drive", exp.name));
        };
        crane_methods::manual_shaping(exp.method)?;
        let room = room(&exp);
        let start = clamp_into(&room, plan.start());
        let crane = SimulatedCrane::of(&exp).map_err(|e| e.to_string())?;
        let control = manual_stack(&exp, start)?;
        let truth = exp.initial;
        let mut live = Live {
            crane,
            control,
            mode: Mode::Manual,
            k: 0,
            stick: [0.0; 3],
            stick_age: 0,
            suppression: true,
            operator_stop: false,
            last: StepOutput::default(),
            measurement: Measurement::default(),
            truth,
            still_samples: 0,
            events: Vec::new(),
            event_count: 0,
            exp,
        };
        live.measurement = live.crane.read(0.0).map_err(|e| e.to_string())?;
        Ok(live)
    }

    /// The experiment served.
    pub(crate) fn experiment(&self) -> &Experiment {
        &self.exp
    }

    /// Sampling time \[s\].
    pub(crate) fn ts(&self) -> f64 {
        self.exp.ts()
    }

    /// The crane's time \[s\].
    pub(crate) fn t(&self) -> f64 {
        self.k as f64 * self.ts()
    }

    /// The mode now.
    #[cfg(test)]
    pub(crate) fn mode(&self) -> Mode {
        self.mode
    }

    /// The true state now.
    #[cfg(test)]
    pub(crate) fn truth(&self) -> State {
        self.truth
    }

    /// The latched fault's text, if any.
    pub(crate) fn fault(&self) -> Option<String> {
        self.last.fault.map(|f| f.to_string())
    }

    /// Takes a request; `Ok` with what it did (for the page's status line), `Err` with why it
    /// was refused (the crane goes on as it was).
    pub(crate) fn request(&mut self, r: Request) -> Result<String, String> {
        match r {
            Request::Stick(s) => self.set_stick(s),
            Request::Suppression(on) => {
                self.suppression = on;
                if self.mode == Mode::Manual {
                    self.control.set_stick(self.stick, on);
                }
                Ok(format!(
                    "sway suppression {} (it takes effect once the trolleys rest)",
                    if on { "on" } else { "off" }
                ))
            }
            Request::Target(to) => self.target(to),
            Request::Stop => {
                self.stick = [0.0; 3];
                self.control.set_stick(self.stick, self.suppression);
                self.control.request_stop();
                self.operator_stop = true;
                Ok("stop asked for: braking, then held".into())
            }
            Request::Reset => {
                *self = Live::new(self.exp.clone())?;
                Ok("reset to the file's start".into())
            }
        }
    }

    fn set_stick(&mut self, s: [f64; 3]) -> Result<String, String> {
        if let Some(bad) = s.iter().find(|v| !(v.is_finite() && v.abs() <= 1.0)) {
            return Err(format!(
                "stick: {bad} is out of range: each axis in [-1, 1], a fraction of its speed limit"
            ));
        }
        let deflected = s.iter().any(|v| *v != 0.0);
        if let Some(why) = self.held_by_fault() {
            return if deflected { Err(why) } else { Ok(String::new()) };
        }
        match self.mode {
            Mode::Auto { target } => {
                if deflected {
                    return Err(format!(
                        "an automatic move to ({:.3}, {:.3}) m is running: stop it, or wait until it arrives",
                        target[0], target[1]
                    ));
                }
                Ok(String::new())
            }
            Mode::Manual => {
                if self.operator_stop && deflected {
                    if !self.control.finished() {
                        return Err(
                            "the stop asked for is still braking; the stick works once it holds".into()
                        );
                    }
                    self.restart_manual()?;
                }
                self.stick = s;
                self.stick_age = 0;
                self.control.set_stick(s, self.suppression);
                Ok(String::new())
            }
        }
    }

    /// Why the crane does not move, when a fault holds it.
    fn held_by_fault(&self) -> Option<String> {
        match self.last.fault {
            Some(f) if !self.operator_stop => {
                Some(format!("the crane is stopped on a fault ({f}); reset to go on"))
            }
            _ => None,
        }
    }

    fn target(&mut self, to: [f64; 2]) -> Result<String, String> {
        if let Some(why) = self.held_by_fault() {
            return Err(why);
        }
        let room = room(&self.exp);
        for (i, (r, v)) in [room.x, room.y].iter().zip(to).enumerate() {
            if !(v.is_finite() && r.contains(v)) {
                return Err(format!(
                    "target {} = {v} m is outside the operator's room [{:.3}, {:.3}] m",
                    ["x", "y"][i],
                    r.min,
                    r.max
                ));
            }
        }
        if let Mode::Auto { .. } = self.mode {
            if !self.control.finished() {
                return Err("an automatic move is running: stop it, or wait until it arrives".into());
            }
        }
        if self.stick.iter().any(|v| *v != 0.0) || !self.at_rest() {
            return Err("release the stick and let the trolleys come to rest before a target".into());
        }
        if self.operator_stop && !self.control.finished() {
            return Err("the stop asked for is still braking".into());
        }
        let m = self.measurement;
        let d = &self.exp.description;
        let from = [m.x, m.y];
        let l = m.l.clamp(room.l.min, room.l.max);
        let mv =
            design_move(from, to, [l, l, l], &d.limits, d.ts, AUTO_DWELL_S).map_err(|e| e.to_string())?;
        let plan = Plan::new(&[mv], d.limits, &d.workspace, d.ts).map_err(|e| e.to_string())?;
        self.control = crane_methods::supervised(self.exp.method, d, &plan, self.exp.supervisor)
            .map_err(|e| e.to_string())?;
        self.mode = Mode::Auto { target: to };
        self.operator_stop = false;
        self.stick = [0.0; 3];
        Ok(format!("moving to ({:.3}, {:.3}) m in {:.2} s", to[0], to[1], mv.t_f))
    }

    /// The stick's path at rest (the jog's reference no longer moves) and the trolleys measured
    /// slower than 5 % of their speed limit: what the damping of a small residual swing moves
    /// them by may go on; a new plan starts from where they are.
    fn at_rest(&self) -> bool {
        use crane_control::Zone;
        matches!(self.last.zone, Zone::Idle | Zone::Dwell) && self.still_samples > 0
    }

    /// The manual stack again, from where the encoders say the crane is.
    fn restart_manual(&mut self) -> Result<(), String> {
        let m = self.measurement;
        let at = clamp_into(&room(&self.exp), [m.x, m.y, m.l]);
        self.control = manual_stack(&self.exp, at)?;
        self.control.set_stick([0.0; 3], self.suppression);
        self.mode = Mode::Manual;
        self.operator_stop = false;
        self.stick = [0.0; 3];
        Ok(())
    }

    /// One sample: the plant's reading, the method's command held over the next `Ts`. `Err` when
    /// the simulated crane cannot go on (it diverged): the server then reports it and resets.
    pub(crate) fn step(&mut self) -> Result<(), String> {
        let hold = (STICK_HOLD_S / self.ts()).round() as u64;
        self.stick_age += 1;
        if self.stick_age > hold && self.stick.iter().any(|v| *v != 0.0) {
            // No stick message for too long: released.
            self.stick = [0.0; 3];
            self.control.set_stick(self.stick, self.suppression);
        }
        let previous = self.measurement;
        let ts = self.ts();
        let drives = self.exp.description.crane.drives();
        let mut clock = VirtualClock;
        let (out, measurement, events) = {
            let mut stepper = Stepper::new(self.control.as_mut(), &mut self.crane, &mut clock, ts, drives)
                .resumed_at(self.k);
            let r = stepper.step().map_err(|e| e.0)?;
            (r.out, r.measurement, r.events.to_vec())
        };
        self.k += 1;
        self.last = out;
        self.measurement = measurement;
        self.truth = self.crane.truth().unwrap_or(self.truth);
        let moved = (measurement.x - previous.x).abs().max((measurement.y - previous.y).abs());
        let slow = 0.05 * self.exp.description.limits.v_max * ts;
        self.still_samples =
            if moved.is_finite() && moved < slow { self.still_samples.saturating_add(1) } else { 0 };
        self.note_events(&events);
        if let Mode::Auto { .. } = self.mode {
            if self.control.finished() && self.last.fault.is_none() {
                // Arrived and dwelt: the stick takes over from where the crane is.
                self.restart_manual()?;
                self.push_event("arrived", "automatic move done; manual mode");
            }
        }
        Ok(())
    }

    fn note_events(&mut self, events: &[Event]) {
        for e in events {
            self.push_event(e.kind.name(), &e.kind.to_string());
        }
    }

    fn push_event(&mut self, kind: &str, text: &str) {
        self.events.push((self.t(), kind.to_string(), text.to_string()));
        self.event_count += 1;
        if self.events.len() > 20 {
            self.events.remove(0);
        }
    }

    /// The newest events `(t [s], kind, text)` and how many there were since the start.
    pub(crate) fn events(&self) -> (&[(f64, String, String)], u64) {
        (&self.events, self.event_count)
    }

    /// What the page shows: SI units (m, rad, s; commands in each drive's unit).
    pub(crate) fn snapshot(&self) -> Json {
        let s = &self.truth;
        let load = s.load_position();
        let m = &self.measurement;
        let reference = self.last.reference.map(|r| [r[0][0], r[1][0], r[2][0]]);
        let (events, count) = self.events();
        json!({
            "type": "state",
            "t": self.t(),
            "mode": match self.mode { Mode::Manual => "manual", Mode::Auto { .. } => "auto" },
            "target": match self.mode { Mode::Auto { target } => Some(target), Mode::Manual => None },
            "suppression": self.suppression,
            "stick": self.stick,
            "trolley": [s.q[0], s.q[1]],
            "rope": s.q[2],
            "swing": [s.q[3], s.q[4]],
            "load": load,
            "measured": [m.x, m.y, m.l, m.theta_x, m.theta_y],
            "reference": reference,
            "command": self.last.command,
            "zone": self.last.zone.name(),
            "fault": self.fault(),
            "held": self.operator_stop && self.control.finished(),
            "events": events.iter().map(|(t, k, x)| json!([t, k, x])).collect::<Vec<_>>(),
            "event_count": count,
        })
    }
}

/// The method's manual stack at `at`, its stick released.
fn manual_stack(exp: &Experiment, at: [f64; 3]) -> Result<BoxedControl, String> {
    crane_methods::manual(exp.method, &exp.description, at, None, exp.supervisor)
}

/// `p` moved into `room` (a measured position a hair outside its edge after a move there).
fn clamp_into(room: &Workspace, p: [f64; 3]) -> [f64; 3] {
    [
        p[0].clamp(room.x.min, room.x.max),
        p[1].clamp(room.y.min, room.y.max),
        p[2].clamp(room.l.min, room.l.max),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `experiments/NAME` as `crane serve` loads it.
    fn experiment(name: &str) -> Experiment {
        let path = format!("{}/../../experiments/{name}", env!("CARGO_MANIFEST_DIR"));
        match crane_sim::experiment::load(std::path::Path::new(&path), crane_sim::experiment::Purpose::Run) {
            Ok(loaded) => loaded.experiment,
            Err(e) => panic!("{path} does not load: {e}"),
        }
    }

    fn live(method: Option<&str>) -> Live {
        let mut exp = experiment("operator.toml");
        if let Some(m) = method {
            exp = exp.with_method(m).unwrap_or_else(|e| panic!("{e}"));
        }
        Live::new(exp).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Steps `every` seconds at a time until the automatic move hands back to the stick, at most
    /// `limit` seconds.
    fn until_manual(l: &mut Live, every: f64, limit: f64) {
        let mut t = 0.0;
        while l.mode() != Mode::Manual {
            run(l, every, None);
            t += every;
            assert!(t < limit, "the automatic move did not end in {limit} s");
        }
    }

    /// Steps for `s` seconds, the stick resent every 0.1 s as the page does while it is held.
    fn run(l: &mut Live, s: f64, stick: Option<[f64; 3]>) -> Vec<State> {
        let n = (s / l.ts()).round() as usize;
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            if let (Some(st), 0) = (stick, i % 10) {
                let r = l.request(Request::Stick(st));
                assert!(r.is_ok(), "{r:?}");
            }
            assert_eq!(l.step(), Ok(()));
            out.push(l.truth());
        }
        out
    }

    fn swing(s: &State) -> f64 {
        s.q[3].abs().max(s.q[4].abs())
    }

    /// Released in the middle of the room: 1.2 s of full stick from x = 0.3 m. (Held into the
    /// room's edge, 0.69 m, the jog's own stop there leaves the load swinging about 1° for good
    /// under `zvd-damped`: README, Known gaps.)
    #[test]
    fn the_stick_drives_the_trolley_and_a_release_stops_it_within_the_braking_distance() {
        let mut l = live(None);
        let x0 = l.truth().q[0];
        let v = l.experiment().description.limits.v_max;
        let a = l.experiment().description.limits.a_max;
        let pushed = run(&mut l, 1.2, Some([1.0, 0.0, 0.0]));
        let at_release = pushed[pushed.len() - 1].q[0];
        // Unshaped, 2 s of full stick from rest travel a·t²/2 up to v/a and v after; the
        assert!(at_release - x0 > 0.02, "1.2 s of full stick moved x by {:.3} m", at_release - x0);
        assert!(run(&mut l, 0.01, Some([0.0; 3])).len() == 1);
        let after = run(&mut l, 8.0, None);
        let farthest = after.iter().map(|s| s.q[0]).fold(f64::MIN, f64::max);
        // The braking distance the limits allow (v²/2a), and the shaper's period on top.
        let braking = v * v / (2.0 * a) + v * 1.1;
        assert!(farthest - at_release < braking, "ran on {:.3} m past the release", farthest - at_release);
        let last = &after[after.len() - 100..];
        let speed = last.iter().map(|s| s.v[0].abs()).fold(0.0, f64::max);
        let sw = after[400..].iter().map(swing).fold(0.0, f64::max).to_degrees();
        assert!(speed < 2e-3, "the trolley still moves at {speed:.4} m/s in the last second");
        assert!(sw < 0.3, "the load swings {sw:.2} deg 4-8 s after the release");
        assert_eq!(l.mode(), Mode::Manual);
    }

    #[test]
    fn a_stick_nobody_resends_is_released() {
        let mut l = live(None);
        assert_eq!(l.request(Request::Stick([0.0, 1.0, 0.0])), Ok(String::new()));
        // Sent once: the dead man's switch releases it after STICK_HOLD_S.
        let states = run(&mut l, 5.0, None);
        let end = states[states.len() - 1];
        assert!(end.v[1].abs() < 1e-3, "y still moves at {:.4} m/s", end.v[1]);
        let v = l.experiment().description.limits.v_max;
        let moved = end.q[1] - states[0].q[1];
        assert!(moved > 0.0 && moved < v * (STICK_HOLD_S + 1.5), "moved {moved:.3} m on one message");
    }

    #[test]
    fn the_suppression_switch_changes_the_swing_after_a_release() {
        // Full stick along y for 2 s and released, once with sway suppression and once without:
        // the swing from 3 to 7 s after the release (the shaped brake takes v/a + T = 2.6 s on
        // the lab rig's 0.3 m rope).
        let mut residual = Vec::new();
        for on in [true, false] {
            let mut l = live(None);
            assert!(l.request(Request::Suppression(on)).is_ok());
            run(&mut l, 0.5, None);
            run(&mut l, 2.0, Some([0.0, 1.0, 0.0]));
            let after = run(&mut l, 7.0, Some([0.0; 3]));
            residual.push(after[300..].iter().map(swing).fold(0.0, f64::max));
        }
        let (on, off) = (residual[0].to_degrees(), residual[1].to_degrees());
        assert!(off > 1.0, "without suppression the load swings on: {off:.2} deg");
        assert!(on < 0.3, "with suppression {on:.2} deg (without {off:.2} deg)");
    }

    #[test]
    fn a_target_is_reached_and_the_stick_takes_over_again() {
        let mut l = live(None);
        run(&mut l, 1.0, None);
        let to = [0.45, 0.25];
        let r = l.request(Request::Target(to));
        assert!(r.as_ref().is_ok_and(|t| t.starts_with("moving to")), "{r:?}");
        assert_eq!(l.mode(), Mode::Auto { target: to });
        // The stick is refused while the move runs; a second target too.
        assert!(l.request(Request::Stick([1.0, 0.0, 0.0])).is_err());
        assert!(l.request(Request::Target([0.3, 0.1])).is_err());
        until_manual(&mut l, 0.1, 20.0);
        let s = l.truth();
        assert!((s.q[0] - to[0]).abs() < 2e-3 && (s.q[1] - to[1]).abs() < 2e-3, "ended at {:?}", &s.q[..2]);
        assert!(swing(&s) < 0.5f64.to_radians(), "swing {:.2} deg at the hand-over", swing(&s).to_degrees());
        assert!(l.fault().is_none());
        // Manual again, from where it is: the stick moves it.
        let before = l.truth().q[1];
        run(&mut l, 2.0, Some([0.0, -1.0, 0.0]));
        assert!(l.truth().q[1] < before - 0.02, "2 s of stick moved y by {:.4} m", l.truth().q[1] - before);
    }

    #[test]
    fn a_target_after_a_jog_is_taken_once_the_crane_rests() {
        let mut l = live(None);
        run(&mut l, 0.5, None);
        run(&mut l, 1.5, Some([0.0, 1.0, 0.0]));
        let mut t = 0.0;
        loop {
            run(&mut l, 0.05, Some([0.0; 3]));
            t += 0.05;
            let s = l.snapshot();
            let zone = s["zone"].as_str().unwrap_or("").to_string();
            if (zone == "idle" || zone == "dwell") && swing(&l.truth()) < 0.002 {
                break;
            }
            assert!(t < 15.0, "never at rest: {s}");
        }
        let s = l.snapshot();
        let r = l.request(Request::Target([0.45, 0.25]));
        assert!(r.is_ok(), "{r:?} after {t:.2} s, still for {} samples, {s}", l.still_samples);
    }

    #[test]
    fn targets_outside_the_room_or_while_moving_are_refused() {
        let mut l = live(None);
        let room = room(l.experiment());
        for bad in [[room.x.max + 0.01, 0.2], [0.3, room.y.min - 0.01], [f64::NAN, 0.2]] {
            let r = l.request(Request::Target(bad));
            assert!(r.as_ref().is_err_and(|m| m.contains("outside the operator's room")), "{bad:?}: {r:?}");
        }
        run(&mut l, 0.5, Some([1.0, 0.0, 0.0]));
        let r = l.request(Request::Target([0.3, 0.2]));
        assert!(r.as_ref().is_err_and(|m| m.contains("release the stick")), "{r:?}");
        assert!(l.request(Request::Stick([1.5, 0.0, 0.0])).is_err_and(|m| m.contains("out of range")));
        assert_eq!(l.mode(), Mode::Manual);
    }

    #[test]
    fn a_stop_holds_the_crane_until_the_stick_starts_it_again() {
        let mut l = live(None);
        run(&mut l, 1.5, Some([1.0, 0.0, 0.0]));
        assert!(l.request(Request::Stop).is_ok());
        run(&mut l, 4.0, None);
        assert!(l.snapshot()["held"] == json!(true), "{}", l.snapshot());
        let held = l.truth().q[0];
        run(&mut l, 1.0, None);
        assert!((l.truth().q[0] - held).abs() < 1e-3);
        // The operator's stop is not a fault: the stick starts the crane again.
        run(&mut l, 2.0, Some([-1.0, 0.0, 0.0]));
        assert!(
            l.truth().q[0] < held - 0.02,
            "2 s of stick after the stop moved x by {:.4} m",
            l.truth().q[0] - held
        );
        assert!(l.request(Request::Reset).is_ok());
        assert_eq!(l.t(), 0.0);
    }

    /// A crane of tonnes on force drives serves as the lab rig does: its stick moves it, a
    /// release stops it, a target is reached.
    #[test]
    fn the_gantry_is_served_too() {
        let mut l = Live::new(experiment("gantry.toml")).unwrap_or_else(|e| panic!("{e}"));
        let v = l.experiment().description.limits.v_max;
        let x0 = l.truth().q[0];
        run(&mut l, 5.0, Some([1.0, 0.0, 0.0]));
        assert!(l.truth().q[0] - x0 > v, "5 s of full stick moved the bridge {:.2} m", l.truth().q[0] - x0);
        let states = run(&mut l, 25.0, Some([0.0; 3]));
        let end = states[states.len() - 1];
        assert!(end.v[0].abs() < 1e-2, "the bridge still moves at {:.3} m/s", end.v[0]);
        assert!(l.fault().is_none(), "{:?}", l.fault());
        let to = [end.q[0] - 2.0, end.q[1] + 1.0];
        let r = l.request(Request::Target(to));
        assert!(r.is_ok(), "{r:?}");
        until_manual(&mut l, 0.5, 60.0);
        let s = l.truth();
        let off = (s.q[0] - to[0]).abs().max((s.q[1] - to[1]).abs());
        assert!(off < 0.01, "ended {off:.4} m off the target");
        assert!(l.fault().is_none(), "{:?}", l.fault());
    }

    #[test]
    fn a_method_without_a_manual_mode_is_refused_with_its_reason() {
        let Ok(exp) = experiment("operator.toml").with_method("mpc") else { panic!() };
        match Live::new(exp) {
            Err(m) => assert!(m.contains("no manual mode"), "{m}"),
            Ok(_) => panic!("mpc served"),
        }
    }
}
