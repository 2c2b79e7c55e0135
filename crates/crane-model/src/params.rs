//! Physical parameters of the crane: Table 1 of the paper, the load and the rig's workspace.
//!
//! Table 1 gives, per actuated axis, the effective coefficients of the independent joint model
//! (7)–(9): `J_e·q̈ + B_e·q̇ = K_e·v − f_d`, in the units of a motor shaft behind a gearbox `r_g`
//! and a pulley `R_p`. Dividing by `r_g·R_p` gives force units (reading notes §2), which is what
//! the plant uses: [`AxisParams::effective_mass`] and friends.

use core::fmt;

/// The three actuated axes, in the order of the paper's state vector (20).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Axis {
    /// Travelling, along the rails \[m\].
    X = 0,
    /// Traversing, along the bridge \[m\].
    Y = 1,
    /// Hoisting: the rope length \[m\].
    L = 2,
}

impl Axis {
    /// All three axes in state order.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::L];

    /// Lower-case name used in files and logs.
    pub const fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::L => "l",
        }
    }
}

/// A parameter that failed validation: which key, what value, what was allowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamError {
    /// Dotted key as written in a configuration file, e.g. `crane.x.inertia`.
    pub key: &'static str,
    /// The offending value.
    pub value: f64,
    /// The allowed range, in words, e.g. `> 0` or `in [0.03, 0.65] m`.
    pub allowed: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}` = {} is invalid: must be {}", self.key, Num(self.value), self.allowed)
    }
}

impl core::error::Error for ParamError {}

/// Displays a number plainly, or in exponent form when very large or very small.
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Checks `value >= 0` and finite.
pub(crate) fn require_non_negative(key: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParamError { key, value, allowed: "finite and >= 0" })
    }
}

/// Checks that `value` is finite.
pub fn require_finite(key: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParamError { key, value, allowed: "finite" })
    }
}

/// Checks `lo <= value <= hi` (and finite).
pub fn require_in(
    key: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    allowed: &'static str,
) -> Result<(), ParamError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ParamError { key, value, allowed })
    }
}

/// What an axis' drive takes as its command, and so the unit of the command `u`, of its limit
/// and of the feedback gains.
///
/// The paper's axis is a DC motor on a voltage, (7)–(9): `J_e·q̈ + B_e·q̇ + f = K_e·v` in the
/// units of its shaft, `r_g·R_p` between them and force units. The other two are the same
/// equation with `r_g = R_p = 1 m`, so the controller, the observers and the plant run unchanged:
///
/// - **force** (a torque-controlled industrial drive): `M·q̈ + B·q̇ + f = F`, `K_e = 1` N per N;
/// - **speed** (a drive with its own speed loop, a first-order lag `τ`): the loop's force
///   `(M/τ)·(v_ref − q̇)`, so `K_e = M/τ` \[N per m/s\] and `B_e = B + M/τ`; the command is the
///   speed reference \[m/s\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum DriveKind {
    /// A DC motor on a voltage \[V\] (Table 1).
    #[default]
    Voltage,
    /// A force (torque) reference \[N\].
    Force,
    /// A speed reference \[m/s\].
    Speed,
}

impl DriveKind {
    /// Every kind.
    pub const ALL: [DriveKind; 3] = [DriveKind::Voltage, DriveKind::Force, DriveKind::Speed];

    /// The name in files.
    pub const fn name(self) -> &'static str {
        match self {
            DriveKind::Voltage => "voltage",
            DriveKind::Force => "force",
            DriveKind::Speed => "speed",
        }
    }
    /// The unit of the command.
    pub const fn unit(self) -> &'static str {
        match self {
            DriveKind::Voltage => "V",
            DriveKind::Force => "N",
            DriveKind::Speed => "m/s",
        }
    }
    /// The kind called `name` in files.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// One actuated axis in Table 1's units: a PM DC motor behind a gearbox and a pulley, eqs. (6)–(9)
/// (or a force or speed drive written in the same form, [`DriveKind`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct AxisParams {
    /// What the drive takes as its command: the unit of `u` on this axis.
    #[cfg_attr(feature = "serde", serde(default))]
    pub drive: DriveKind,
    /// `J_e`, total effective inertia of the axis, motor and crane parts [kg·m].
    pub inertia: f64,
    /// `B_e`, total effective viscous damping, including back EMF [N·s].
    pub damping: f64,
    /// `r_g`, gear reduction ratio, `0 < r_g` [-].
    pub gear_ratio: f64,
    /// `R_p`, pulley radius \[m\].
    pub pulley_radius: f64,
    /// `K_e = K_m/R_m`, torque per volt [N·m/V].
    pub voltage_gain: f64,
    /// `α1` of (15), Coulomb friction when moving in the positive direction [N·m].
    pub coulomb_pos: f64,
    /// `α2` of (15), Coulomb friction when moving in the negative direction [N·m].
    pub coulomb_neg: f64,
}

impl AxisParams {
    /// `r_g·R_p`, the factor between the paper's units and force units \[m\].
    pub fn transmission(&self) -> f64 {
        self.gear_ratio * self.pulley_radius
    }
    /// `J_e/(r_g·R_p)`, the axis' effective mass in force units \[kg\].
    pub fn effective_mass(&self) -> f64 {
        self.inertia / self.transmission()
    }
    /// `B_e/(r_g·R_p)`, viscous damping in force units [N·s/m].
    pub fn effective_damping(&self) -> f64 {
        self.damping / self.transmission()
    }
    /// `K_e/(r_g·R_p)`, drive force per volt [N/V].
    pub fn force_per_volt(&self) -> f64 {
        self.voltage_gain / self.transmission()
    }
    /// `α1/(r_g·R_p)`, Coulomb friction force for positive motion \[N\].
    pub fn coulomb_pos_force(&self) -> f64 {
        self.coulomb_pos / self.transmission()
    }
    /// `α2/(r_g·R_p)`, Coulomb friction force for negative motion \[N\].
    pub fn coulomb_neg_force(&self) -> f64 {
        self.coulomb_neg / self.transmission()
    }
    /// Steady speed at a constant voltage without friction and load, `K_e·v/B_e` [m/s].
    pub fn steady_speed(&self, volts: f64) -> f64 {
        self.voltage_gain * volts / self.damping
    }
}

/// The crane's physical parameters: Table 1 and the load.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct CraneParams {
    /// `m`, load mass, a point mass \[kg\].
    pub load_mass: f64,
    /// `g`, gravitational acceleration [m/s²].
    pub gravity: f64,
    /// Travelling axis, Table 1 row "Traveling".
    pub x: AxisParams,
    /// Traversing axis, Table 1 row "Traversing".
    pub y: AxisParams,
    /// Hoisting axis, Table 1 row "Hoisting".
    pub l: AxisParams,
}

impl Default for CraneParams {
    /// Table 1 of the paper with `m = 0.8 kg`, `g = 9.81 m/s²`.
    fn default() -> Self {
        CraneParams {
            load_mass: 0.8,
            gravity: 9.81,
            x: AxisParams {
                drive: DriveKind::Voltage,
                inertia: 75e-4,
                damping: 96.3e-3,
                gear_ratio: 13e-3,
                pulley_radius: 37.5e-3,
                voltage_gain: 14e-4,
                coulomb_pos: 23e-4,
                coulomb_neg: 21e-4,
            },
            y: AxisParams {
                drive: DriveKind::Voltage,
                inertia: 40e-4,
                damping: 97.5e-3,
                gear_ratio: 13e-3,
                pulley_radius: 37.5e-3,
                voltage_gain: 14e-4,
                coulomb_pos: 14e-4,
                coulomb_neg: 11e-4,
            },
            l: AxisParams {
                drive: DriveKind::Voltage,
                inertia: 66e-4,
                damping: 24.5e-2,
                gear_ratio: 13e-3,
                pulley_radius: 13.5e-3,
                voltage_gain: 14e-4,
                coulomb_pos: 13e-4,
                coulomb_neg: 14e-4,
            },
        }
    }
}

impl CraneParams {
    /// The unit of each axis' command `[x, y, l]`: `V`, `N` or `m/s` by its drive.
    pub fn command_units(&self) -> [&'static str; 3] {
        self.drives().map(DriveKind::unit)
    }

    /// The drive of each axis `[x, y, l]`.
    pub fn drives(&self) -> [DriveKind; 3] {
        [self.x.drive, self.y.drive, self.l.drive]
    }

    /// The parameters of one axis.
    pub fn axis(&self, axis: Axis) -> &AxisParams {
        match axis {
            Axis::X => &self.x,
            Axis::Y => &self.y,
            Axis::L => &self.l,
        }
    }

    /// Mutable access to one axis.
    pub fn axis_mut(&mut self, axis: Axis) -> &mut AxisParams {
        match axis {
            Axis::X => &mut self.x,
            Axis::Y => &mut self.y,
            Axis::L => &mut self.l,
        }
    }

    /// Validates every parameter; the error names the key, the value and the allowed range.
    ///
    /// The ranges are physical ([`ranges`]): an axis is checked in the force units the plant
    /// integrates (its moving mass, time constant, acceleration per unit command and friction),
    /// and the error names the key the file wrote for the axis' drive (`inertia` or `mass`,
    /// `voltage_gain` or `time_constant`). Keys are `crane.…`; a file's `[plant]` renames them.
    pub fn validate(&self) -> Result<(), ParamError> {
        ranges::LOAD_MASS.check("crane.load_mass", self.load_mass)?;
        ranges::GRAVITY.check("crane.gravity", self.gravity)?;
        for (axis, keys) in Axis::ALL.iter().zip(AXIS_KEYS.iter()) {
            self.axis(*axis).validate(keys, self.load_mass, self.gravity)?;
        }
        Ok(())
    }
}

/// A closed range `[lo, hi]` of a parameter, with the words a [`ParamError`] gives for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// The smallest value allowed.
    pub lo: f64,
    /// The largest value allowed.
    pub hi: f64,
    /// The range in words, with its unit: `in [0.001, 100000] kg`.
    pub allowed: &'static str,
}

impl Bound {
    /// True when `v` is finite and in `[lo, hi]`.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.lo && v <= self.hi
    }
    /// `Ok` when `v` is in the range, else the error of `key` = `v`.
    pub fn check(&self, key: &'static str, v: f64) -> Result<(), ParamError> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(ParamError { key, value: v, allowed: self.allowed })
        }
    }
}

/// The physically meaningful ranges of a crane's parameters, wide enough for a desk model of a
/// few hundred grams and a 100 t bridge crane, narrow enough that every value is of some crane
/// (a value outside is a typo or a unit slip, which would otherwise show up as a diverging run).
///
/// An axis is bounded in the force units of the plant (`M·q̈ + B·q̇ + f = F_u·u`, notes §2),
/// which do not depend on how the file writes it (Table 1's motor and gearbox, a force or a
/// speed drive): the paper's rig has `M` = 15, 8 and 38 kg, `M/B` = 78, 41 and 27 ms,
/// `F_u/M` = 0.19, 0.35 and 0.21 m/s² per V and friction 3 %, 2 % and 2 % of the weight it moves;
/// `experiments/gantry.toml` 12 t, 3 t and 0.8 t, 6 s, 5 s and 0.27 s, 1/M per N and 0.7 %.
pub mod ranges {
    use super::Bound;

    /// `m`, the load \[kg\]: a gram to 100 t.
    pub const LOAD_MASS: Bound = Bound { lo: 1e-3, hi: 1e5, allowed: "in [0.001, 100000] kg" };
    /// `g` \[m/s²\]: a tenth of the Moon's to ten times the Earth's.
    pub const GRAVITY: Bound = Bound { lo: 0.1, hi: 100.0, allowed: "in [0.1, 100] m/s^2" };
    /// `r_g`, the gear ratio \[-\] (1 for force and speed drives).
    pub const GEAR_RATIO: Bound = Bound { lo: 1e-4, hi: 10.0, allowed: "in [0.0001, 10]" };
    /// `R_p`, the pulley's radius \[m\] (1 m for force and speed drives).
    pub const PULLEY_RADIUS: Bound = Bound { lo: 1e-3, hi: 10.0, allowed: "in [0.001, 10] m" };
    /// `M = J_e/(r_g·R_p)`, an axis' moving mass without the load \[kg\]: 100 g (a desk model's
    /// trolley) to 1000 t (a large bridge), as a force or speed drive's `mass`.
    pub const AXIS_MASS: Bound = Bound { lo: 0.1, hi: 1e6, allowed: "in [0.1, 1e6] kg" };
    /// [`AXIS_MASS`] as a voltage drive's `inertia` reaches it.
    pub const AXIS_MASS_OF_INERTIA: &str =
        "such that J_e/(r_g·R_p), the axis' moving mass, is in [0.1, 1e6] kg";
    /// `K_e/J_e = F_u/M`, the drive's acceleration of the axis per unit of command
    /// \[m/s² per V or N\]: a force drive's `1/M`, the rig's 0.2 per V, a 1000 V drive of 1 m/s²
    /// at most.
    pub const DRIVE_GAIN: Bound = Bound {
        lo: 1e-6,
        hi: 1e3,
        allowed:
            "such that K_e/J_e, the drive's acceleration of the axis, is in [1e-6, 1000] m/s^2 per unit \
                  of command",
    };
    /// `τ`, a speed drive's speed-loop time constant \[s\]: 1 ms (a loop faster than the sample
    /// would not be seen) to 100 s.
    pub const SPEED_LOOP: Bound = Bound { lo: 1e-3, hi: 100.0, allowed: "in [0.001, 100] s" };
    /// `J_e/B_e = M/B`, the axis' mechanical time constant \[s\]: 1 ms (no crane axis comes to
    /// its speed faster) to 10⁶ s (next to no viscous damping; none at all is the plant's
    /// `damping = false`).
    pub const TIME_CONSTANT: Bound = Bound {
        lo: 1e-3,
        hi: 1e6,
        allowed: "such that the axis' time constant J_e/B_e (mass/damping) is in [0.001, 1e6] s",
    };
    /// [`TIME_CONSTANT`] as a speed drive's mechanical `damping` reaches it (`B_e = B + M/τ`).
    pub const TIME_CONSTANT_OF_SPEED: &str =
        "such that the axis' time constant mass/(damping + mass/time_constant) is at least 0.001 s";
    /// The largest Coulomb friction over the weight `(M + m)·g` of what the axis moves: a
    /// friction coefficient of 1 (rolling friction is 0.1–1 %, the rig's trolleys 3 %).
    pub const FRICTION_COEFFICIENT: f64 = 1.0;
    /// [`FRICTION_COEFFICIENT`] for a voltage drive, in Table 1's units.
    pub const FRICTION_OF_VOLTAGE: &str =
        "in [0, r_g·R_p·(J_e/(r_g·R_p) + load_mass)·gravity] (Table 1 units): \
                                           at most the weight of the axis and the load";
    /// [`FRICTION_COEFFICIENT`] for a force or speed drive \[N\].
    pub const FRICTION_OF_FORCE: &str =
        "in [0, (mass + load_mass)·gravity] N: at most the weight of the axis and the load";
}

/// The dotted keys of one axis as the file writes them, `crane.x.…` (the plant's are the same
/// under `plant.`).
struct AxisKeys {
    inertia: &'static str,
    mass: &'static str,
    damping: &'static str,
    gear_ratio: &'static str,
    pulley_radius: &'static str,
    voltage_gain: &'static str,
    time_constant: &'static str,
    coulomb_pos: &'static str,
    coulomb_neg: &'static str,
}

macro_rules! axis_keys {
    ($a:literal) => {
        AxisKeys {
            inertia: concat!("crane.", $a, ".inertia"),
            mass: concat!("crane.", $a, ".mass"),
            damping: concat!("crane.", $a, ".damping"),
            gear_ratio: concat!("crane.", $a, ".gear_ratio"),
            pulley_radius: concat!("crane.", $a, ".pulley_radius"),
            voltage_gain: concat!("crane.", $a, ".voltage_gain"),
            time_constant: concat!("crane.", $a, ".time_constant"),
            coulomb_pos: concat!("crane.", $a, ".coulomb_pos"),
            coulomb_neg: concat!("crane.", $a, ".coulomb_neg"),
        }
    };
}

const AXIS_KEYS: [AxisKeys; 3] = [axis_keys!("x"), axis_keys!("y"), axis_keys!("l")];

impl AxisParams {
    /// Checks the axis against [`ranges`] with a load of `load_mass` \[kg\] under `gravity`
    /// \[m/s²\]; errors name the key of the axis' drive.
    fn validate(&self, keys: &AxisKeys, load_mass: f64, gravity: f64) -> Result<(), ParamError> {
        use ranges::*;
        let err = |key, value, allowed| Err(ParamError { key, value, allowed });
        GEAR_RATIO.check(keys.gear_ratio, self.gear_ratio)?;
        PULLEY_RADIUS.check(keys.pulley_radius, self.pulley_radius)?;
        let mass = self.effective_mass();
        if !AXIS_MASS.contains(mass) {
            return match self.drive {
                DriveKind::Voltage => err(keys.inertia, self.inertia, AXIS_MASS_OF_INERTIA),
                _ => err(keys.mass, self.inertia, AXIS_MASS.allowed),
            };
        }
        match self.drive {
            // K_e = M/τ.
            DriveKind::Speed => SPEED_LOOP.check(keys.time_constant, self.inertia / self.voltage_gain)?,
            _ if !DRIVE_GAIN.contains(self.voltage_gain / self.inertia) => {
                return err(keys.voltage_gain, self.voltage_gain, DRIVE_GAIN.allowed);
            }
            _ => {}
        }
        if !TIME_CONSTANT.contains(self.inertia / self.damping) {
            return match self.drive {
                // The file's damping is the mechanical part, B = B_e − M/τ.
                DriveKind::Speed => {
                    err(keys.damping, self.damping - self.voltage_gain, TIME_CONSTANT_OF_SPEED)
                }
                _ => err(keys.damping, self.damping, TIME_CONSTANT.allowed),
            };
        }
        let weight = FRICTION_COEFFICIENT * (mass + load_mass) * gravity;
        let allowed = match self.drive {
            DriveKind::Voltage => FRICTION_OF_VOLTAGE,
            _ => FRICTION_OF_FORCE,
        };
        for (key, v) in [(keys.coulomb_pos, self.coulomb_pos), (keys.coulomb_neg, self.coulomb_neg)] {
            if !(v.is_finite() && v >= 0.0 && v / self.transmission() <= weight) {
                return err(key, v, allowed);
            }
        }
        Ok(())
    }
}

/// A closed interval `[min, max]` of one coordinate \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Range {
    /// Lower end \[m\].
    pub min: f64,
    /// Upper end \[m\].
    pub max: f64,
}

impl Range {
    /// `[min, max]`.
    pub const fn new(min: f64, max: f64) -> Self {
        Range { min, max }
    }
    /// An unbounded range, for test configurations without end stops.
    pub const UNBOUNDED: Range = Range { min: f64::NEG_INFINITY, max: f64::INFINITY };
    /// True when `min <= v <= max`.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }
}

/// The rig's workspace: trolley travel and rope length range, notes §6 (INTECO 3D crane).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Workspace {
    /// Travel along the rails, `x` \[m\]; default `[0, 0.72]`.
    pub x: Range,
    /// Travel along the bridge, `y` \[m\]; default `[0, 0.88]`.
    pub y: Range,
    /// Rope length `l` \[m\]; default `[0.03, 0.65]` (0.62 m of rope travel, never a zero-length
    /// pendulum).
    pub l: Range,
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace { x: Range::new(0.0, 0.72), y: Range::new(0.0, 0.88), l: Range::new(0.03, 0.65) }
    }
}

impl Workspace {
    /// A workspace without end stops on the trolley and no upper rope limit, for tests of the free
    /// dynamics (the rope still stops at 1 mm: the swing equations divide by `l`).
    pub const UNBOUNDED: Workspace =
        Workspace { x: Range::UNBOUNDED, y: Range::UNBOUNDED, l: Range { min: 1e-3, max: f64::INFINITY } };

    /// The range of one axis.
    pub fn axis(&self, axis: Axis) -> &Range {
        match axis {
            Axis::X => &self.x,
            Axis::Y => &self.y,
            Axis::L => &self.l,
        }
    }

    /// Validates the ranges: ordered, not NaN, and a rope that never reaches zero length.
    pub fn validate(&self) -> Result<(), ParamError> {
        const KEYS: [(&str, &str); 3] = [
            ("workspace.x.min", "workspace.x.max"),
            ("workspace.y.min", "workspace.y.max"),
            ("workspace.l.min", "workspace.l.max"),
        ];
        for (axis, (kmin, kmax)) in Axis::ALL.iter().zip(KEYS) {
            let r = self.axis(*axis);
            if r.min.is_nan() || r.min == f64::INFINITY {
                return Err(ParamError { key: kmin, value: r.min, allowed: "a number below max" });
            }
            if r.max.is_nan() || r.max < r.min + 1e-3 {
                return Err(ParamError {
                    key: kmax,
                    value: r.max,
                    allowed: "a number at least 1 mm above min",
                });
            }
        }
        if self.l.min.is_nan() || self.l.min <= 0.0 {
            return Err(ParamError {
                key: "workspace.l.min",
                value: self.l.min,
                allowed: "> 0 m (the swing equations divide by l)",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::ranges::*;
    use super::*;
    use std::format;

    /// `[lo, hi]` as a [`ParamError`] prints numbers.
    fn interval(b: Bound) -> std::string::String {
        format!("[{}, {}]", Num(b.lo), Num(b.hi))
    }

    #[test]
    fn every_range_says_its_own_bounds() {
        for b in
            [LOAD_MASS, GRAVITY, GEAR_RATIO, PULLEY_RADIUS, AXIS_MASS, DRIVE_GAIN, SPEED_LOOP, TIME_CONSTANT]
        {
            assert!(b.allowed.contains(&interval(b)), "{b:?} does not say {}", interval(b));
        }
        // The same ranges reached through another key.
        assert!(AXIS_MASS_OF_INERTIA.contains(&interval(AXIS_MASS)));
        assert!(TIME_CONSTANT_OF_SPEED.contains(&format!("at least {} s", Num(TIME_CONSTANT.lo))));
    }
}
