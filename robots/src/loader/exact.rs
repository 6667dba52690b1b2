//! Fixed-length arrays in model and task files that refuse extra values: `toml` fills a
//! `[T; N]` from the first `N` values of a longer array and drops the rest, so
//! `point = [0.1, 0.2, 0.3]` would pass as `[0.1, 0.2]`. Use with `#[serde(deserialize_with)]`
//! (and `#[serde(default)]` on optional fields).

use serde::de::Error;
use serde::{Deserialize, Deserializer};

fn exact<T, E: Error, const N: usize>(v: Vec<T>) -> Result<[T; N], E> {
    let n = v.len();
    v.try_into()
        .map_err(|_| E::custom(format!("expected an array of {N} values, found {n}")))
}

/// `[T; N]`, exactly `N` values.
pub fn array<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    exact(Vec::<T>::deserialize(d)?)
}

/// `Option<[T; N]>`, exactly `N` values when given.
pub fn option<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<Vec<T>>::deserialize(d)?.map(exact).transpose()
}

/// `Option<Vec<[T; N]>>`, every element exactly `N` values.
pub fn option_vec<'de, D, T, const N: usize>(d: D) -> Result<Option<Vec<[T; N]>>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    match Option::<Vec<Vec<T>>>::deserialize(d)? {
        None => Ok(None),
        Some(rows) => rows
            .into_iter()
            .map(exact)
            .collect::<Result<_, _>>()
            .map(Some),
    }
}

#[cfg(test)]
mod tests {
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    struct S {
        #[serde(deserialize_with = "super::array")]
        p: [f64; 2],
        #[serde(default, deserialize_with = "super::option")]
        q: Option<[usize; 2]>,
        #[serde(default, deserialize_with = "super::option_vec")]
        r: Option<Vec<[f64; 2]>>,
    }

    #[test]
    fn arrays_of_the_wrong_length_are_errors() {
        let s: S = toml::from_str("p = [1.0, 2.0]\nq = [3, 4]\nr = [[5.0, 6.0]]").unwrap();
        assert_eq!(
            (s.p, s.q, s.r),
            ([1.0, 2.0], Some([3, 4]), Some(vec![[5.0, 6.0]]))
        );
        let s: S = toml::from_str("p = [1.0, 2.0]").unwrap();
        assert_eq!((s.q, s.r), (None, None));
        for bad in [
            "p = [1.0, 2.0, 3.0]",
            "p = [1.0]",
            "p = [1.0, 2.0]\nq = [3, 4, 5]",
            "p = [1.0, 2.0]\nr = [[5.0, 6.0], [7.0]]",
        ] {
            let e = toml::from_str::<S>(bad).unwrap_err().to_string();
            assert!(e.contains("expected an array of 2 values"), "{bad}: {e}");
        }
    }
}
