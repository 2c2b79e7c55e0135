//! The controller's input: what the encoders read at a sample. A simulator, a rig driver or a test
//! produces it; the controller and the supervisor consume it.

/// What the controller sees at a sample: encoder positions \[m\] and swing angles \[rad\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurement {
    /// Trolley position along the rails \[m\].
    pub x: f64,
    /// Trolley position along the bridge \[m\].
    pub y: f64,
    /// Rope length \[m\].
    pub l: f64,
    /// Swing angle `θx` \[rad\].
    pub theta_x: f64,
    /// Swing angle `θy` \[rad\].
    pub theta_y: f64,
    /// Bit `i` set: channel `i` (`x, y, l, θx, θy`) is stale, its sample was lost and the value
    /// repeats the last one. Consumers should not treat it as new information.
    pub stale: u8,
}

impl Measurement {
    /// The five values in state order `[x, y, l, θx, θy]`.
    pub fn to_array(&self) -> [f64; 5] {
        [self.x, self.y, self.l, self.theta_x, self.theta_y]
    }
    /// From `[x, y, l, θx, θy]`, nothing stale.
    pub fn from_array(a: [f64; 5]) -> Self {
        Measurement { x: a[0], y: a[1], l: a[2], theta_x: a[3], theta_y: a[4], stale: 0 }
    }
}
