//! Arrays read from files have exactly the length their key needs: `force = [1, 0, 0, 5]` for a
//! 3-vector is an error, not a silently dropped value (serde's fixed-size arrays ignore extra
//! elements). No allocation: the elements are read one by one.

use core::fmt;
use core::marker::PhantomData;

use serde::de::{Deserialize, Deserializer, Error, IgnoredAny, SeqAccess, Visitor};

/// Exactly `N` values of `T`.
pub struct Exact<T, const N: usize>(pub [T; N]);

struct ExactVisitor<T, const N: usize>(PhantomData<T>);

impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for ExactVisitor<T, N> {
    type Value = Exact<T, N>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "an array of exactly {N} values")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out: [Option<T>; N] = core::array::from_fn(|_| None);
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = Some(seq.next_element()?.ok_or_else(|| A::Error::invalid_length(i, &self))?);
        }
        let mut n = N;
        while seq.next_element::<IgnoredAny>()?.is_some() {
            n += 1;
        }
        if n > N {
            return Err(A::Error::invalid_length(n, &self));
        }
        Ok(Exact(out.map(|v| v.expect("filled above"))))
    }
}

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_seq(ExactVisitor(PhantomData))
    }
}

/// `[f64; N]`, exactly: `#[serde(deserialize_with = "crane_model::exact::arr")]`.
pub fn arr<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    Exact::<f64, N>::deserialize(d).map(|e| e.0)
}
