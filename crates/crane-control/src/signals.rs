//! One schema for signals: every block describes its signals once, as a name, a unit and a value.
//!
//! A block implements [`Signals`] by calling the visitor once per signal, always in the same order
//! and always the same signals, whatever its state. Log headers, log rows, JSON, plots and any later
//! stream are all generated from that one visit, so a header cannot disagree with its rows.
//!
//! ```
//! use crane_control::signals::{Signal, Signals, Value};
//!
//! struct Speed(f64);
//! const SPEED: Signal = Signal::new("v", "m/s", "trolley speed");
//! impl Signals for Speed {
//!     fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
//!         f(&SPEED, Value::Real(self.0));
//!     }
//! }
//! let mut names = [""; 1];
//! Speed(0.3).visit(&mut |s, _| names[0] = s.name);
//! assert_eq!(names, ["v"]);
//! ```

/// `signals` per axis `[x, y, l]` in the unit of each kind of drive, `[kind][axis]`
/// ([`crane_model::DriveKind`] as the index): the signals of a command, their unit chosen without
/// building a signal per sample.
pub const fn per_drive(signals: [Signal; 3]) -> [[Signal; 3]; 3] {
    let mut out = [signals; 3];
    let mut k = 0;
    while k < 3 {
        let unit = crane_model::DriveKind::ALL[k].unit();
        let mut i = 0;
        while i < 3 {
            out[k][i] = Signal { unit, ..signals[i] };
            i += 1;
        }
        k += 1;
    }
    out
}

/// One signal's description: what a log column is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Signal {
    /// Column name, `snake_case`, unique within a log.
    pub name: &'static str,
    /// SI unit (`m`, `m/s`, `rad`, `V`, `N`, `s`, `-` for a pure number, `""` for text).
    pub unit: &'static str,
    /// What it is, with the paper's equation where there is one.
    pub doc: &'static str,
}

impl Signal {
    /// A signal description.
    pub const fn new(name: &'static str, unit: &'static str, doc: &'static str) -> Self {
        Signal { name, unit, doc }
    }
}

/// A signal's value at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A real number in the signal's unit (NaN where the signal has no value at this sample).
    Real(f64),
    /// A count, an index or a bit mask.
    Int(i64),
    /// A name from a fixed vocabulary (a zone, a fault kind).
    Text(&'static str),
}

/// A block that reports its internal signals.
pub trait Signals {
    /// Calls `f` once per signal, in a fixed order, with the value of the last step.
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value));
}

/// Visits `N` signals of one kind: per axis `x, y, l`, per trolley axis, per angle.
pub(crate) fn visit_each<const N: usize>(
    f: &mut dyn FnMut(&Signal, Value),
    signals: &[Signal; N],
    values: [f64; N],
) {
    for (s, v) in signals.iter().zip(values) {
        f(s, Value::Real(v));
    }
}

/// Visits the signals of a command's three axes, `values` in the unit of each axis' drive, from
/// the `[kind][axis]` table of [`per_drive`].
#[inline]
pub fn visit_commands(
    f: &mut dyn FnMut(&Signal, Value),
    table: &[[Signal; 3]; 3],
    drives: [crane_model::DriveKind; 3],
    values: [f64; 3],
) {
    match drives {
        [a, b, c] if a == b && b == c => visit_each(f, &table[a as usize], values),
        _ => {
            for i in 0..3 {
                f(&table[drives[i] as usize][i], Value::Real(values[i]));
            }
        }
    }
}

/// The same signals as `block`, every value replaced by NaN: the block did not run this sample.
pub(crate) fn visit_absent(block: &dyn Signals, f: &mut dyn FnMut(&Signal, Value)) {
    block.visit(&mut |s, v| {
        let absent = match v {
            Value::Real(_) => Value::Real(f64::NAN),
            other => other,
        };
        f(s, absent)
    });
}
