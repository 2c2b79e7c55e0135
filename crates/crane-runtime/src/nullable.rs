//! Reading back floats that JSON wrote as `null`: serde_json writes a NaN (or an infinity) as
//! `null`, and the metrics use NaN for a figure a run does not have, so `null` reads back as NaN.
//! Every finite value reads back to the last bit (with serde_json's `float_roundtrip`).

use serde::{Deserialize, Deserializer};

/// A float, `null` read as NaN.
pub fn real<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// An array of floats, each `null` read as NaN.
pub fn reals<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v = Vec::<Option<f64>>::deserialize(d)?;
    let n = v.len();
    let a: [Option<f64>; N] = v
        .try_into()
        .map_err(|_| serde::de::Error::invalid_length(n, &format!("an array of {N} numbers").as_str()))?;
    Ok(a.map(|x| x.unwrap_or(f64::NAN)))
}

/// A drive's command unit (`V`, `N`, `m/s`, or `-` where drives differ), as the static name the
/// metrics hold.
pub fn command_unit(name: &str) -> Option<&'static str> {
    crane_model::DriveKind::ALL.into_iter().map(|k| k.unit()).chain(["-"]).find(|u| *u == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct T {
        #[serde(deserialize_with = "real")]
        a: f64,
        #[serde(deserialize_with = "reals")]
        b: [f64; 2],
    }

    #[test]
    fn null_reads_back_as_nan_and_numbers_as_written() {
        let t: T = serde_json::from_str(r#"{"a": null, "b": [-0.0, null]}"#).unwrap();
        assert!(t.a.is_nan() && t.b[0] == 0.0 && t.b[0].is_sign_negative() && t.b[1].is_nan());
        assert!(serde_json::from_str::<T>(r#"{"a": 1, "b": [1]}"#).is_err());
        assert_eq!(command_unit("m/s"), Some("m/s"));
        assert_eq!(command_unit("A"), None);
    }
}
