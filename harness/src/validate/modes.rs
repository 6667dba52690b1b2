//! Mode sequences: run-length compression (paper Fig. 8) and the Levenshtein edit distance
//! between two run sequences.

use serde::Serialize;

/// Compress a sequence into runs `(value, length)` of equal consecutive values.
///
/// `runs(&['a', 'a', 'b', 'a'])` is `[('a', 2), ('b', 1), ('a', 1)]`; an empty sequence has
/// no runs.
pub fn runs<T: PartialEq + Clone>(seq: &[T]) -> Vec<(T, usize)> {
    let mut out: Vec<(T, usize)> = Vec::new();
    for x in seq {
        match out.last_mut() {
            Some((v, n)) if v == x => *n += 1,
            _ => out.push((x.clone(), 1)),
        }
    }
    out
}

/// Levenshtein distance (unit-cost insertions, deletions and substitutions) between `a` and `b`.
pub fn levenshtein<T: PartialEq>(a: &[T], b: &[T]) -> usize {
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0usize; b.len() + 1];
    for (i, x) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, y) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(x != y);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// Edit distance between the run sequences of `a` and `b`: the Levenshtein distance between
/// their lists of run labels (run lengths are ignored, so a mode switch that comes a few
/// intervals early or late costs nothing, while a missing or extra phase costs 1 or 2).
pub fn run_edit_distance<T: PartialEq + Clone>(a: &[T], b: &[T]) -> usize {
    let ra: Vec<T> = runs(a).into_iter().map(|r| r.0).collect();
    let rb: Vec<T> = runs(b).into_iter().map(|r| r.0).collect();
    levenshtein(&ra, &rb)
}

/// Fraction of positions where `a` and `b` agree (1 for two empty sequences).
pub fn agreement<T: PartialEq>(a: &[T], b: &[T]) -> f64 {
    let n = a.len().max(b.len());
    if n == 0 {
        return 1.0;
    }
    a.iter().zip(b).filter(|(x, y)| x == y).count() as f64 / n as f64
}

/// Runs with the mode's JSON name, e.g. `[["sticking", 12], ["separated", 5]]`.
pub fn named_runs<T: PartialEq + Clone + Serialize>(seq: &[T]) -> Vec<(String, usize)> {
    runs(seq)
        .into_iter()
        .map(|(m, n)| (mode_name(&m), n))
        .collect()
}

/// The serde name of a mode (`"sticking"`, `"sliding+"`, `"at_limit"`, ...).
pub fn mode_name<T: Serialize>(m: &T) -> String {
    match serde_json::to_value(m) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(v) => v.to_string(),
        Err(_) => "?".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robots::ContactMode::*;

    #[test]
    fn runs_and_distance_on_hand_made_sequences() {
        assert_eq!(runs::<u8>(&[]), vec![]);
        assert_eq!(runs(&[1, 1, 2, 2, 2, 1]), vec![(1, 2), (2, 3), (1, 1)]);
        assert_eq!(levenshtein(b"kitten", b"sitting"), 3);
        assert_eq!(levenshtein::<u8>(b"", b"abc"), 3);
        assert_eq!(levenshtein(b"abc", b"abc"), 0);
        let plan = [Sticking, Sticking, Separated, Separated, Sticking];
        let late = [Sticking, Sticking, Sticking, Separated, Sticking];
        assert_eq!(run_edit_distance(&plan, &late), 0);
        assert!((agreement(&plan, &late) - 0.8).abs() < 1e-12);
        let missing_flight = [Sticking; 5];
        assert_eq!(run_edit_distance(&plan, &missing_flight), 2);
        assert_eq!(
            named_runs(&plan),
            vec![
                ("sticking".to_string(), 2),
                ("separated".to_string(), 2),
                ("sticking".to_string(), 1)
            ]
        );
    }
}
