//! One loop over the I/O seam, for every method, every I/O and every clock:
//!
//! ```text
//! wait for k·Ts (the clock says how late) → read y[k] → u[k] = control(y[k]) → hold u[k] over [k·Ts, (k+1)·Ts)
//! ```
//!
//! On a clock that keeps real time ([`Clock::now`]) each record carries its timing
//! ([`crate::timing::Timing`]): the wake's lateness, the time from the wake to the command
//! written, and whether that was after the next deadline `(k+1)·Ts`.
//!
//! [`Stepper::step`] returns one [`Record`] per sample; logging, metrics, move tracking and events
//! are observers of that stream ([`crate::observe`]).

use crane_control::method::Control;
use crane_model::DriveKind;

use crate::events::{Event, EventKind};
use crate::io::{Clock, CraneIo, RunError};
use crate::record::Record;
use crate::timing::Timing;

/// The sampled loop.
pub struct Stepper<'a> {
    control: &'a mut dyn Control,
    io: &'a mut dyn CraneIo,
    clock: &'a mut dyn Clock,
    ts: f64,
    k: u64,
    events: Vec<Event>,
    drives: [DriveKind; 3],
}

impl<'a> Stepper<'a> {
    /// A loop sampled every `ts` \[s\] over `drives`, whose kinds give the commands' units
    /// ([`crane_model::CraneParams::drives`]).
    pub fn new(
        control: &'a mut dyn Control,
        io: &'a mut dyn CraneIo,
        clock: &'a mut dyn Clock,
        ts: f64,
        drives: [DriveKind; 3],
    ) -> Self {
        Stepper { control, io, clock, ts, k: 0, events: Vec::new(), drives }
    }

    /// The same loop resumed at sample `k`: a loop stepped one sample at a time from outside (from
    /// another language, say) makes a stepper per sample, each resumed where the last left off.
    pub fn resumed_at(mut self, k: u64) -> Self {
        self.k = k;
        self
    }

    /// The control stack.
    pub fn control(&self) -> &dyn Control {
        self.control
    }

    /// The control stack, to ask it for something between samples (a controlled stop).
    pub fn control_mut(&mut self) -> &mut dyn Control {
        self.control
    }

    /// The I/O.
    pub fn io(&self) -> &dyn CraneIo {
        self.io
    }

    /// Time of the next sample \[s\].
    pub fn t(&self) -> f64 {
        self.k as f64 * self.ts
    }

    /// One sample.
    pub fn step(&mut self) -> Result<Record<'_>, RunError> {
        let t = self.t();
        self.events.clear();
        let tick = self.clock.wait_until(t)?;
        let truth = self.io.truth();
        let measurement = self.io.read(t)?;
        self.io.drain_events(&mut self.events);
        let out = self.control.step(&measurement);
        let mut newly = out.stop.newly_distrusted;
        if out.fault_detected_now {
            if let Some(f) = out.fault {
                self.events.push(Event { t, kind: EventKind::FaultDetected(f) });
                newly &= !(1 << f.channel);
            }
        }
        for channel in (0..5).filter(|c| newly & (1 << c) != 0) {
            let open_loop = channel < 3 && out.stop.open_loop & (1 << channel) != 0;
            self.events.push(Event { t, kind: EventKind::ChannelDistrusted { channel, open_loop } });
        }
        if out.stop_complete_now {
            self.events.push(Event { t, kind: EventKind::StopComplete { open_loop: out.stop.open_loop } });
        }
        if let (Some(r), Some(move_index)) = (out.replan, out.move_index) {
            if r.extended() {
                self.events.push(Event {
                    t,
                    kind: EventKind::ReplanExtended { move_index, replan: r, ts: self.ts },
                });
            }
        }
        self.io.write(t, out.command, self.ts)?;
        let timing = self.clock.now().map(|written| Timing {
            jitter: tick.lateness,
            compute: (written - (t + tick.lateness)).max(0.0),
            deadline_miss: written > t + self.ts,
        });
        self.io.drain_events(&mut self.events);
        let k = self.k;
        self.k += 1;
        Ok(Record {
            k,
            t,
            tick,
            timing,
            truth,
            measurement,
            out,
            drives: self.drives,
            events: &self.events,
            control: &*self.control,
        })
    }
}
