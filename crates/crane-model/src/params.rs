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
    pub fn validate(&self) -> Result<(), ParamError> {
        // Physically meaningful bounds, wide enough for a lab rig and a 100 t bridge crane.
        require_in("crane.load_mass", self.load_mass, 1e-3, 1e5, "in [0.001, 100000] kg")?;
        require_in("crane.gravity", self.gravity, 0.1, 100.0, "in [0.1, 100] m/s^2")?;
        const KEYS: [[&str; 7]; 3] = [
            [
                "crane.x.inertia",
                "crane.x.damping",
                "crane.x.gear_ratio",
                "crane.x.pulley_radius",
                "crane.x.voltage_gain",
                "crane.x.coulomb_pos",
                "crane.x.coulomb_neg",
            ],
            [
                "crane.y.inertia",
                "crane.y.damping",
                "crane.y.gear_ratio",
                "crane.y.pulley_radius",
                "crane.y.voltage_gain",
                "crane.y.coulomb_pos",
                "crane.y.coulomb_neg",
            ],
            [
                "crane.l.inertia",
                "crane.l.damping",
                "crane.l.gear_ratio",
                "crane.l.pulley_radius",
                "crane.l.voltage_gain",
                "crane.l.coulomb_pos",
                "crane.l.coulomb_neg",
            ],
        ];
        for (axis, keys) in Axis::ALL.iter().zip(KEYS.iter()) {
            let p = self.axis(*axis);
            require_in(keys[0], p.inertia, 1e-12, 1e9, "in [1e-12, 1e9] (Table 1 units)")?;
            require_in(keys[1], p.damping, 1e-12, 1e9, "in [1e-12, 1e9] (Table 1 units)")?;
            require_in(keys[2], p.gear_ratio, 1e-6, 1e3, "in [1e-6, 1000]")?;
            require_in(keys[3], p.pulley_radius, 1e-6, 100.0, "in [1e-6, 100] m")?;
            require_in(keys[4], p.voltage_gain, 1e-12, 1e9, "in [1e-12, 1e9] (Table 1 units)")?;
            require_in(keys[5], p.coulomb_pos, 0.0, 1e9, "in [0, 1e9] (Table 1 units)")?;
            require_in(keys[6], p.coulomb_neg, 0.0, 1e9, "in [0, 1e9] (Table 1 units)")?;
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
