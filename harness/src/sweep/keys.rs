//! Key paths into a task file: dot-separated table keys and list indices, e.g.
//! `time.duration.1`, `cost.track.0.target`, `periodic.stride.min`, `mu`. In a state list
//! (`initial.q = [0.0, 0.0]`) an entry may also be named by its coordinate: `final.q.x`.
//! A missing key in an existing table is added (the task parser then says whether the task
//! has such a key); a list entry must exist.

use super::PerturbScales;
use robots::Model;
use std::path::Path;

/// The value at `key`, if there is one (indices only, no coordinate names).
pub fn get<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut segs = key.split('.');
    let mut cur = table.get(segs.next()?)?;
    for s in segs {
        cur = match cur {
            toml::Value::Table(t) => t.get(s)?,
            toml::Value::Array(a) => a.get(s.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "a list",
        toml::Value::Table(_) => "a table",
    }
}

/// The index of list entry `seg` of the list at `path` (`len` entries): a number, or, in a
/// state list (`initial.q`, `final.v`, `waypoint.0.q`), a coordinate name of `model`.
fn index(seg: &str, path: &str, len: usize, model: &Model) -> Result<usize, String> {
    let state = path.ends_with(".q") || path.ends_with(".v");
    let i = match seg.parse::<usize>() {
        Ok(i) => i,
        Err(_) if !state => {
            return Err(format!(
                "'{path}' is a list: give an index (0..{len}), not '{seg}'"
            ))
        }
        Err(_) => model.coordinate(seg).ok_or_else(|| {
            format!(
                "'{path}' is a list: give an index (0..{len}) or a coordinate name of the \
                 model '{}' ({}), not '{seg}'",
                model.name,
                model.coordinates().join(", ")
            )
        })?,
    };
    if i >= len {
        return Err(format!("'{path}' has {len} entries; there is no entry {i}"));
    }
    Ok(i)
}

/// The leaves of a table as `(dotted key path, value)`: nested tables are walked, lists and
/// scalars are leaves.
pub fn leaves(t: &toml::Table) -> Vec<(String, toml::Value)> {
    let mut out = Vec::new();
    for (k, v) in t {
        match v {
            toml::Value::Table(inner) if !inner.is_empty() => out.extend(
                leaves(inner)
                    .into_iter()
                    .map(|(kk, vv)| (format!("{k}.{kk}"), vv)),
            ),
            other => out.push((k.clone(), other.clone())),
        }
    }
    out
}

/// A value a sweep may set: no NaN or infinity anywhere in it (they have no JSON form).
pub fn check_finite(v: &toml::Value) -> Result<(), String> {
    match v {
        toml::Value::Float(x) if !x.is_finite() => Err(format!("{x} is not a finite number")),
        toml::Value::Array(a) => a.iter().try_for_each(check_finite),
        toml::Value::Table(t) => t.values().try_for_each(check_finite),
        _ => Ok(()),
    }
}

/// Set the value at `key`, creating missing tables on the way.
pub fn set(
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
    model: &Model,
) -> Result<(), String> {
    let segs: Vec<&str> = key.split('.').collect();
    if segs.iter().any(|s| s.trim().is_empty()) {
        return Err("a key path is dot-separated names or indices, none of them empty".into());
    }
    let mut cur: &mut toml::Value = table
        .entry(segs[0].to_string())
        .or_insert_with(|| empty_or(&segs, 0, &value));
    for (n, s) in segs.iter().enumerate().skip(1) {
        let path = segs[..n].join(".");
        cur = match cur {
            toml::Value::Table(t) => t
                .entry(s.to_string())
                .or_insert_with(|| empty_or(&segs, n, &value)),
            toml::Value::Array(a) => {
                let i = index(s, &path, a.len(), model)?;
                &mut a[i]
            }
            other => {
                return Err(format!(
                    "'{path}' is {}, which has no entry '{s}'",
                    kind(other)
                ))
            }
        };
    }
    *cur = value;
    Ok(())
}

/// The placeholder inserted for a missing segment `n`: the value itself at the last one,
/// else an empty table.
fn empty_or(segs: &[&str], n: usize, value: &toml::Value) -> toml::Value {
    if n + 1 == segs.len() {
        value.clone()
    } else {
        toml::Value::Table(toml::Table::new())
    }
}

/// Make the task's paths (a model file, a guess file) absolute, so that the job's task file
/// loads from any folder.
pub fn absolutize_paths(table: &mut toml::Table, task_dir: &Path) {
    if let Some(toml::Value::String(m)) = table.get_mut("model") {
        if robots::builtin(m).is_err() {
            *m = task_dir.join(&*m).display().to_string();
        }
    }
    if let Some(toml::Value::Table(g)) = table.get_mut("guess") {
        if let Some(toml::Value::String(f)) = g.get_mut("file") {
            *f = task_dir.join(&*f).display().to_string();
        }
    }
}

/// Set `[guess.perturb]` to `{ seed, q, v }` (replacing one the task may have).
pub fn set_perturbation(table: &mut toml::Table, seed: u64, s: &PerturbScales) {
    let mut p = toml::Table::new();
    p.insert("seed".into(), toml::Value::Integer(seed as i64));
    p.insert("q".into(), toml::Value::Float(s.q));
    p.insert("v".into(), toml::Value::Float(s.v));
    let guess = table
        .entry("guess".to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(g) = guess {
        g.insert("perturb".into(), toml::Value::Table(p));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brick() -> Model {
        robots::builtin("brick_pt").unwrap()
    }

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn sets_tables_indices_and_coordinate_names() {
        let m = brick();
        let mut t = table("knots = 30\n[final]\nq = [1.0, 0.0]\n[[cost.track]]\ntarget = 1.0\n");
        set(&mut t, "final.q.x", toml::Value::Float(2.0), &m).unwrap();
        set(&mut t, "final.q.1", toml::Value::Float(0.5), &m).unwrap();
        set(&mut t, "cost.track.0.target", toml::Value::Float(6.0), &m).unwrap();
        set(
            &mut t,
            "time.duration",
            toml::Value::Array(vec![1.0.into(), 2.0.into()]),
            &m,
        )
        .unwrap();
        set(&mut t, "mu", toml::Value::Float(0.3), &m).unwrap();
        assert_eq!(get(&t, "final.q.0"), Some(&toml::Value::Float(2.0)));
        assert_eq!(get(&t, "final.q.1"), Some(&toml::Value::Float(0.5)));
        assert_eq!(
            get(&t, "cost.track.0.target"),
            Some(&toml::Value::Float(6.0))
        );
        assert_eq!(get(&t, "time.duration.1"), Some(&toml::Value::Float(2.0)));
        assert_eq!(get(&t, "mu"), Some(&toml::Value::Float(0.3)));
    }

    #[test]
    fn bad_paths_say_what_is_there() {
        let m = brick();
        let mut t = table("knots = 30\n[final]\nq = [1.0, 0.0]\n");
        let e = set(&mut t, "final.q.y", 1.0.into(), &m).unwrap_err();
        assert!(
            e.contains("'final.q' is a list") && e.contains("x, z"),
            "{e}"
        );
        let e = set(&mut t, "final.q.5", 1.0.into(), &m).unwrap_err();
        assert!(e.contains("has 2 entries"), "{e}");
        let e = set(&mut t, "knots.x", 1.0.into(), &m).unwrap_err();
        assert!(e.contains("'knots' is an integer"), "{e}");
        let e = set(&mut t, "final..q", 1.0.into(), &m).unwrap_err();
        assert!(e.contains("none of them empty"), "{e}");
        // Coordinate names only in state lists.
        let mut t = table("[[cost.track]]\ntarget = 1.0\n");
        let e = set(&mut t, "cost.track.x.target", 1.0.into(), &m).unwrap_err();
        assert!(e.contains("give an index (0..1), not 'x'"), "{e}");
    }

    #[test]
    fn set_tables_are_walked_to_their_leaves() {
        let t = table("[set]\nsolver.penalty = 10.0\n\"terrain.type\" = \"flat\"\n");
        let set = t["set"].as_table().unwrap();
        let mut l = leaves(set);
        l.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(
            l[0],
            ("solver.penalty".to_string(), toml::Value::Float(10.0))
        );
        assert_eq!(
            l[1],
            (
                "terrain.type".to_string(),
                toml::Value::String("flat".into())
            )
        );
        assert!(check_finite(&toml::Value::Array(vec![f64::NAN.into()])).is_err());
    }
}
