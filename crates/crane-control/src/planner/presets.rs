//! The trajectories of Table 2 by name (reading notes §5 for the hoisting row).

use crane_model::Workspace;

use super::plan::{err, Limits, Move, Plan, PlanError, MAX_MOVES};

/// The rows of Table 2 for one trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table2 {
    /// `(a_xr, a_yr)` [m/s²].
    pub a_r: f64,
    /// `(v_xr, v_yr)` [m/s].
    pub v_r: f64,
    /// `(x_r0, y_r0)` \[m\].
    pub r0: f64,
    /// `(x_rf, y_rf)` \[m\].
    pub rf: f64,
    /// `t_b` \[s\].
    pub t_b: f64,
    /// `t_f` \[s\].
    pub t_f: f64,
    /// `a_lr` [m/s²].
    pub a_lr: f64,
    /// `v_lr` [m/s].
    pub v_lr: f64,
    /// `l_r0`, rope at pick-up and set-down \[m\].
    pub l_r0: f64,
    /// `l_rf`, rope while carried \[m\].
    pub l_rf: f64,
}

/// The trajectories of Table 2 by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// "Slow motion": `t_b = 4 s`, `t_f = 9 s`, rope 0.25 → 0.05 m.
    Slow,
    /// "Fast motion": `t_b = 2 s`, `t_f = 5 s`, rope 0.20 → 0.10 m (reading notes §5: the printed
    /// `l_r0 = 0.02` contradicts its own row; 0.20 is the consistent reading).
    Fast,
}

impl Preset {
    /// From `"slow"` or `"fast"`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "slow" => Some(Preset::Slow),
            "fast" => Some(Preset::Fast),
            _ => None,
        }
    }
    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Slow => "slow",
            Preset::Fast => "fast",
        }
    }
    /// Table 2's row.
    pub fn table2(self) -> Table2 {
        match self {
            Preset::Slow => Table2 {
                a_r: 22.5e-3,
                v_r: 9e-2,
                r0: 5e-2,
                rf: 50e-2,
                t_b: 4.0,
                t_f: 9.0,
                a_lr: 50e-3,
                v_lr: 10e-2,
                l_r0: 25e-2,
                l_rf: 5e-2,
            },
            Preset::Fast => Table2 {
                a_r: 75e-3,
                v_r: 15e-2,
                r0: 5e-2,
                rf: 50e-2,
                t_b: 2.0,
                t_f: 5.0,
                a_lr: 100e-3,
                v_lr: 10e-2,
                l_r0: 20e-2,
                l_rf: 10e-2,
            },
        }
    }
    /// The first move of the round trip: `(r0, r0) → (rf, rf)`.
    pub fn forward(self, dwell: f64) -> Move {
        let t = self.table2();
        Move {
            from: [t.r0, t.r0],
            to: [t.rf, t.rf],
            rope_start: t.l_r0,
            rope_lift: t.l_rf,
            rope_end: t.l_r0,
            t_b: t.t_b,
            t_f: t.t_f,
            hoist_blend: t.v_lr / t.a_lr,
            dwell,
        }
    }
    /// The move back: `(rf, rf) → (r0, r0)`.
    pub fn back(self, dwell: f64) -> Move {
        let f = self.forward(dwell);
        Move { from: f.to, to: f.from, ..f }
    }
}

impl Plan {
    /// The paper's round trip (move, dwell, move back, dwell), `repetitions` times.
    pub fn round_trip(
        preset: Preset,
        repetitions: usize,
        dwell: f64,
        limits: Limits,
        workspace: &Workspace,
        ts: f64,
    ) -> Result<Self, PlanError> {
        if repetitions == 0 || 2 * repetitions > MAX_MOVES {
            return Err(err(None, "repetitions", repetitions as f64, "must be in [1, 32]"));
        }
        let mut moves = [preset.forward(dwell); MAX_MOVES];
        for r in 0..repetitions {
            moves[2 * r] = preset.forward(dwell);
            moves[2 * r + 1] = preset.back(dwell);
        }
        Plan::new(&moves[..2 * repetitions], limits, workspace, ts)
    }
}
