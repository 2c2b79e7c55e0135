//! The load's mass from the hoist while it hoists (beyond the paper): [`MassEstimate`] and its
//! state [`MassState`].

use crane_model::dynamics::Coefficients;

use crate::disturbance::{coulomb, hoist_load};

/// The load's mass from the hoist while it hoists, in place of the believed
/// `m` in the disturbance (12)–(14) once the hoist has both lifted and lowered.
///
/// While the hoist moves, its equation (9) with (14) leaves the load as what the drive holds
/// beyond the model: `r = F_u·u − B·l̇ − f_c(l̇) − M·l̈ = −m·(g − l̈)` (small angles), so each
/// sample gives `m = −r/(g − l̈)`, with `l̇` and `l̈` the reference's (the hoist follows it within
/// a tenth of a millimetre; the observer's `l̇` is no use here: (23) absorbs the very force that is
/// sought into a bias of its velocity through the hoist's large `B`), counted once
/// the reference acceleration has held for `settle` samples (the hoist follows a change of it
/// within the loop's time constant). Coulomb friction and a damping other than
/// Table 1's bias the lifting samples one way and the lowering ones the other; their mean,
/// `m̂ = (m̄_up + m̄_down)/2`, cancels both to first order. A load lighter or heavier than
/// believed then no longer pulls the trolleys by `(m − m̂)·g·θ` through the swing terms of (12)–(13),
/// nor needs the hoist's integrator to hold it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassEstimate {
    /// Smallest hoisting speed of a sample that counts \[m/s\]; default 0.03.
    pub min_speed: f64,
    /// Samples the reference hoisting acceleration must have held before a sample counts \[-\];
    /// default 10 (0.1 s).
    pub settle: u32,
    /// Samples each way before the estimate is used \[-\]; default 20.
    pub samples: u32,
    /// The estimate is kept within `[range[0]·m, range[1]·m]` of the believed mass \[-\];
    /// default `[0.25, 4]`.
    pub range: [f64; 2],
}

impl Default for MassEstimate {
    fn default() -> Self {
        MassEstimate { min_speed: 0.03, settle: 10, samples: 20, range: [0.25, 4.0] }
    }
}

/// The running sums of [`MassEstimate`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MassState {
    /// `Σ m` of the lifting and the lowering samples \[kg\].
    pub sum: [f64; 2],
    /// Their counts.
    pub count: [u32; 2],
    /// The hoist's applied command, reference acceleration and reference speed of the last
    /// sample [V, m/s², m/s].
    pub last: [f64; 3],
    /// Samples the reference hoisting acceleration has held.
    pub held: u32,
    /// `m̂` once both ways have their samples \[kg\].
    pub estimate: Option<f64>,
}

impl MassEstimate {
    /// The sample of the last step: the hoist's command against its model `c` at the reference's
    /// speed and acceleration, counted when that acceleration has held and the hoist encoder is
    /// trusted (bit 2 of `rejected` clear).
    #[inline(always)]
    pub(crate) fn observe(&self, c: &Coefficients, st: &mut MassState, rejected: u8) {
        let [u, a, v] = st.last;
        if rejected & (1 << 2) != 0 || libm::fabs(v) < self.min_speed || st.held < self.settle {
            return;
        }
        let drive = [c.force_per_volt[2], c.damping[2], c.mass[2]];
        let m = hoist_load(drive, c.gravity, u, v, a, coulomb(c, 2, v));
        if !m.is_finite() {
            return;
        }
        let way = if v < 0.0 { 0 } else { 1 };
        st.sum[way] += m;
        st.count[way] = st.count[way].saturating_add(1);
        if st.count.iter().all(|&n| n >= self.samples) {
            let mean = 0.5 * (st.sum[0] / st.count[0] as f64 + st.sum[1] / st.count[1] as f64);
            let believed = c.load_mass;
            st.estimate = Some(mean.clamp(self.range[0] * believed, self.range[1] * believed));
        }
    }
}

impl MassState {
    /// Keeps this step's hoist command `u` and reference acceleration `a` and speed `v` for the
    /// next step's sample, and how long `a` has held.
    #[inline(always)]
    pub(crate) fn record(&mut self, u: f64, a: f64, v: f64) {
        self.held = if libm::fabs(a - self.last[1]) < 1e-9 { self.held.saturating_add(1) } else { 0 };
        self.last = [u, a, v];
    }
}
