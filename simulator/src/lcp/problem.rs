//! The LCP data `(M, q)`, its validation, and the JSON file format.
//!
//! The file format is `{"M": [[m00, m01, ...], [m10, ...], ...], "q": [q0, q1, ...]}` with `M`
//! given row by row. JSON has no literal for NaN or infinity, so values such as `"NaN"` or
//! `"Infinity"` written as strings are recognised and rejected by name (`M[1][2] is NaN`), and
//! any other non-number entry is rejected with its position.

use super::LcpError;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A linear complementarity problem: find `z >= 0` with `w = M z + q >= 0` and `z' w = 0`.
///
/// Built only through [`LcpProblem::new`] (or the JSON readers, which call it), so every value
/// holds a square, finite `M` and a finite `q` of matching length. A 0x0 problem is allowed and
/// is trivially solved by the empty vector.
#[derive(Debug, Clone, PartialEq)]
pub struct LcpProblem {
    m: DMatrix<f64>,
    q: DVector<f64>,
}

impl LcpProblem {
    /// Validates and wraps `(M, q)`.
    ///
    /// Errors: [`LcpError::NotSquare`] (`M is 3x4, not square`), [`LcpError::QLength`]
    /// (`q has length 2 but M is 3x3`), [`LcpError::NonFiniteM`] (`M[1][2] is NaN`),
    /// [`LcpError::NonFiniteQ`] (`q[0] is inf`).
    pub fn new(m: DMatrix<f64>, q: DVector<f64>) -> Result<Self, LcpError> {
        let (rows, cols) = m.shape();
        if rows != cols {
            return Err(LcpError::NotSquare { rows, cols });
        }
        if q.len() != rows {
            return Err(LcpError::QLength {
                len: q.len(),
                n: rows,
            });
        }
        for i in 0..rows {
            for j in 0..cols {
                let v = m[(i, j)];
                if !v.is_finite() {
                    return Err(LcpError::NonFiniteM {
                        row: i,
                        col: j,
                        value: v,
                    });
                }
            }
        }
        if let Some((index, &value)) = q.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(LcpError::NonFiniteQ { index, value });
        }
        Ok(Self { m, q })
    }

    /// Builds a problem from `M` given as rows and `q`; validates like [`LcpProblem::new`].
    ///
    /// Ragged rows give [`LcpError::Format`]; a row count different from a row length gives
    /// [`LcpError::NotSquare`].
    pub fn from_rows(rows: &[Vec<f64>], q: &[f64]) -> Result<Self, LcpError> {
        let nrows = rows.len();
        let ncols = rows.first().map_or(0, Vec::len);
        for (i, r) in rows.iter().enumerate() {
            if r.len() != ncols {
                return Err(LcpError::Format(format!(
                    "M row {i} has {} entries but row 0 has {ncols}",
                    r.len()
                )));
            }
        }
        let m = DMatrix::from_fn(nrows, ncols, |i, j| rows[i][j]);
        LcpProblem::new(m, DVector::from_column_slice(q))
    }

    /// The matrix `M` (n x n).
    pub fn m(&self) -> &DMatrix<f64> {
        &self.m
    }

    /// The vector `q` (length n).
    pub fn q(&self) -> &DVector<f64> {
        &self.q
    }

    /// The dimension n.
    pub fn dim(&self) -> usize {
        self.q.len()
    }

    /// Returns `(M, q)`.
    pub fn into_parts(self) -> (DMatrix<f64>, DVector<f64>) {
        (self.m, self.q)
    }

    /// Parses the JSON format `{"M": [[...], ...], "q": [...]}` (M row-major).
    ///
    /// Errors name the problem: [`LcpError::Json`] for text that is not JSON,
    /// [`LcpError::Format`] for a missing or mistyped field or a non-number entry (with its
    /// position), and the [`LcpProblem::new`] errors for shape and non-finite values (including
    /// the strings `"NaN"`, `"Infinity"`, `"-Infinity"`, `"inf"`).
    pub fn from_json_str(text: &str) -> Result<Self, LcpError> {
        // Own reader: numbers are correctly rounded, so dumped problems reload bit for bit.
        let value = super::json::parse(text).map_err(LcpError::Json)?;
        Self::from_json_value(&value)
    }

    /// Parses an already decoded JSON value; see [`LcpProblem::from_json_str`]. (A value
    /// decoded by `serde_json` itself may have numbers off by one ulp unless its
    /// `float_roundtrip` feature is on; [`LcpProblem::from_json_str`] does not have that issue.)
    pub fn from_json_value(value: &Value) -> Result<Self, LcpError> {
        let obj = value.as_object().ok_or_else(|| {
            LcpError::Format(format!(
                "expected a JSON object with fields \"M\" and \"q\", found {}",
                describe(value)
            ))
        })?;
        let m_val = obj
            .get("M")
            .ok_or_else(|| LcpError::Format("missing field \"M\"".into()))?;
        let q_val = obj
            .get("q")
            .ok_or_else(|| LcpError::Format("missing field \"q\"".into()))?;
        let m_rows = m_val.as_array().ok_or_else(|| {
            LcpError::Format(format!(
                "\"M\" must be an array of rows, found {}",
                describe(m_val)
            ))
        })?;
        let mut rows = Vec::with_capacity(m_rows.len());
        for (i, row) in m_rows.iter().enumerate() {
            let entries = row.as_array().ok_or_else(|| {
                LcpError::Format(format!(
                    "M[{i}] must be an array of numbers, found {}",
                    describe(row)
                ))
            })?;
            let mut r = Vec::with_capacity(entries.len());
            for (j, e) in entries.iter().enumerate() {
                r.push(number(e, &format!("M[{i}][{j}]"))?);
            }
            rows.push(r);
        }
        let q_entries = q_val.as_array().ok_or_else(|| {
            LcpError::Format(format!(
                "\"q\" must be an array of numbers, found {}",
                describe(q_val)
            ))
        })?;
        let mut q = Vec::with_capacity(q_entries.len());
        for (i, e) in q_entries.iter().enumerate() {
            q.push(number(e, &format!("q[{i}]"))?);
        }
        // Shape errors take precedence over ragged rows only when the rows agree.
        if let Some(first) = rows.first() {
            if first.len() != rows.len() && rows.iter().all(|r| r.len() == first.len()) {
                return Err(LcpError::NotSquare {
                    rows: rows.len(),
                    cols: first.len(),
                });
            }
        }
        Self::from_rows(&rows, &q)
    }

    /// Reads and parses a JSON problem file; see [`LcpProblem::from_json_str`].
    ///
    /// A file that cannot be read gives [`LcpError::Io`] naming the path.
    pub fn from_json_file(path: &Path) -> Result<Self, LcpError> {
        let text = std::fs::read_to_string(path).map_err(|source| LcpError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text)
    }

    /// The problem in the JSON file format, one row of `M` per line. Numbers are printed in
    /// shortest round-trip form, so parsing the text gives back exactly the same problem.
    pub fn to_json_string(&self) -> String {
        let n = self.dim();
        let mut s = String::from("{\"M\": [");
        for i in 0..n {
            s.push_str(if i == 0 { "\n  [" } else { ",\n  [" });
            for j in 0..n {
                if j > 0 {
                    s.push_str(", ");
                }
                push_f64(&mut s, self.m[(i, j)]);
            }
            s.push(']');
        }
        s.push_str(if n == 0 {
            "],\n \"q\": ["
        } else {
            "\n ],\n \"q\": ["
        });
        for (i, &v) in self.q.iter().enumerate() {
            if i > 0 {
                s.push_str(", ");
            }
            push_f64(&mut s, v);
        }
        s.push_str("]}\n");
        s
    }

    /// Writes the problem to `path` in the JSON file format.
    ///
    /// The text goes to a temporary file in the same directory first, which is then renamed
    /// over `path`, so a reader never sees a half-written file (rename is atomic on one file
    /// system). On error the temporary file is removed.
    pub fn write_json(&self, path: &Path) -> Result<(), LcpError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let io_err = |source| LcpError::Io {
            path: path.to_path_buf(),
            source,
        };
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path.file_name().ok_or_else(|| {
            io_err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "path has no file name",
            ))
        })?;
        let tmp = dir.join(format!(
            ".{}.{}.{}.tmp",
            name.to_string_lossy(),
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let result = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(self.to_json_string().as_bytes())?;
            f.sync_all()?;
            drop(f);
            std::fs::rename(&tmp, path)
        })();
        if let Err(e) = result {
            let _ = std::fs::remove_file(&tmp);
            return Err(io_err(e));
        }
        Ok(())
    }
}

fn push_f64(s: &mut String, v: f64) {
    // serde_json prints the shortest representation that parses back to the same f64.
    s.push_str(&serde_json::to_string(&v).expect("finite f64 serialises"));
}

fn describe(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("the boolean {b}"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) => format!("the string {s:?}"),
        Value::Array(a) => format!("an array of {} entries", a.len()),
        Value::Object(_) => "an object".into(),
    }
}

/// A JSON entry as f64; the usual spellings of NaN and infinity given as strings are mapped to
/// those values so that validation reports them as non-finite by position.
fn number(v: &Value, at: &str) -> Result<f64, LcpError> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .ok_or_else(|| LcpError::Format(format!("{at} is {n}, not representable as f64"))),
        Value::String(s) => {
            let t = s.trim().to_ascii_lowercase();
            let t = t.strip_prefix('+').unwrap_or(&t);
            match t {
                "nan" | "-nan" => Ok(f64::NAN),
                "inf" | "infinity" => Ok(f64::INFINITY),
                "-inf" | "-infinity" => Ok(f64::NEG_INFINITY),
                _ => Err(LcpError::Format(format!(
                    "{at} is the string {s:?}, not a number"
                ))),
            }
        }
        other => Err(LcpError::Format(format!(
            "{at} is {}, not a number",
            describe(other)
        ))),
    }
}

impl Serialize for LcpProblem {
    /// Serialises as `{"M": [[row 0], [row 1], ...], "q": [...]}`.
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let n = self.dim();
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| self.m[(i, j)]).collect())
            .collect();
        let mut st = serializer.serialize_struct("LcpProblem", 2)?;
        st.serialize_field("M", &rows)?;
        st.serialize_field("q", self.q.as_slice())?;
        st.end()
    }
}

impl<'de> Deserialize<'de> for LcpProblem {
    /// Deserialises the JSON file format with full validation (see
    /// [`LcpProblem::from_json_value`]); works with any self-describing format.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let v = Value::deserialize(deserializer)?;
        LcpProblem::from_json_value(&v).map_err(serde::de::Error::custom)
    }
}
