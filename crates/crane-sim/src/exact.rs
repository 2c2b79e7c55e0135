//! Arrays in experiment files have exactly the length their key needs: `to = [0.5, 0.5, 0.5]`
//! for a 2-vector is an error, not a silently dropped value (serde's fixed-size arrays ignore
//! extra elements). Use with `#[serde(default, deserialize_with = "exact::opt")]` and friends.

use serde::de::{Deserialize, Deserializer};

pub use crane_model::exact::{arr, Exact};

/// `Option<[f64; N]>`, exactly.
pub fn opt<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Option<[f64; N]>, D::Error> {
    Option::<Exact<f64, N>>::deserialize(d).map(|o| o.map(|e| e.0))
}

/// `Option<[[f64; 2]; 3]>` (a range per axis), exactly.
pub fn opt_spans3<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[[f64; 2]; 3]>, D::Error> {
    Option::<Exact<Exact<f64, 2>, 3>>::deserialize(d).map(|o| o.map(|e| e.0.map(|s| s.0)))
}

/// `Vec<[f64; N]>` (rows), each exactly.
pub fn rows<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Vec<[f64; N]>, D::Error> {
    Vec::<Exact<f64, N>>::deserialize(d).map(|v| v.into_iter().map(|e| e.0).collect())
}
