//! A sweep as a Slurm job array: `DIR/sweep.sbatch` with one array task per unfinished job,
//! each running `ctopt sweep run-one DIR ID` (the local runner's code path). The folder must be
//! on a filesystem that the compute nodes share, at the same path; the ctopt binary too.

use std::path::Path;
use std::process::Command;

/// Options of the job array.
#[derive(Clone, Debug, Default)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// Wall time per array task (`--time`, e.g. `00:30:00`).
    pub time: Option<String>,
    /// At most this many array tasks at once (`%N`).
    pub throttle: Option<usize>,
    /// Memory per array task (`--mem`, e.g. `2G`).
    pub mem: Option<String>,
    /// The ctopt binary the tasks run (default: this one).
    pub ctopt: Option<String>,
}

/// `0-3,5,7-9`: the ids (sorted, distinct) as Slurm's `--array` list.
pub fn id_ranges(ids: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        out.push(if j > i {
            format!("{}-{}", ids[i], ids[j])
        } else {
            ids[i].to_string()
        });
        i = j + 1;
    }
    out.join(",")
}

/// A value for a `#SBATCH` line: no newline, no shell metacharacters it would need quoting for.
fn plain(flag: &str, v: &str) -> Result<(), String> {
    if v.is_empty()
        || v.chars()
            .any(|c| c.is_whitespace() || "'\"`$;&|<>\\".contains(c))
    {
        return Err(format!("--{flag} '{v}': not a plain Slurm value"));
    }
    Ok(())
}

/// Single-quoted for the shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The batch script for the jobs `ids` of the sweep folder `dir` (absolute).
pub fn script(dir: &Path, ids: &[usize], o: &SlurmOptions) -> Result<String, String> {
    let ctopt = match &o.ctopt {
        Some(c) => c.clone(),
        None => std::env::current_exe()
            .and_then(std::fs::canonicalize)
            .map_err(|e| format!("cannot find the ctopt binary to run: {e} (give --ctopt PATH)"))?
            .display()
            .to_string(),
    };
    let dir_s = dir.display().to_string();
    // `#SBATCH --output=` takes the path up to the first blank, drops quotes and
    // backslashes, and reads `%` as a pattern.
    if dir_s.contains(|c: char| c.is_whitespace() || "%'\"\\".contains(c)) {
        return Err(format!(
            "{dir_s}: a sweep folder for Slurm may not contain whitespace, quotes, backslashes or '%'"
        ));
    }
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "sweep".into())
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect::<String>();
    let mut s = String::from("#!/bin/bash\n");
    s.push_str("# Written by `ctopt sweep --slurm`: one array task per unfinished job of this\n");
    s.push_str("# sweep folder; each runs the job exactly as the local runner does.\n");
    s.push_str(&format!("#SBATCH --job-name=ctopt-{name}\n"));
    let mut array = id_ranges(ids);
    if let Some(n) = o.throttle {
        if n == 0 {
            return Err("--throttle must be at least 1".into());
        }
        array.push_str(&format!("%{n}"));
    }
    s.push_str(&format!("#SBATCH --array={array}\n"));
    s.push_str("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n");
    s.push_str(&format!("#SBATCH --output={dir_s}/slurm/%A_%a.out\n"));
    if let Some(p) = &o.partition {
        plain("partition", p)?;
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &o.time {
        plain("time", t)?;
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(m) = &o.mem {
        plain("mem", m)?;
        s.push_str(&format!("#SBATCH --mem={m}\n"));
    }
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "exec {} sweep run-one {} \"$SLURM_ARRAY_TASK_ID\"\n",
        quote(&ctopt),
        quote(&dir_s)
    ));
    Ok(s)
}

/// Write `DIR/sweep.sbatch` (and the `DIR/slurm/` log folder) for `ids`.
pub fn write_script(
    dir: &Path,
    ids: &[usize],
    o: &SlurmOptions,
) -> Result<std::path::PathBuf, String> {
    let text = script(dir, ids, o)?;
    std::fs::create_dir_all(dir.join("slurm"))
        .map_err(|e| format!("{}: cannot create: {e}", dir.join("slurm").display()))?;
    let f = dir.join("sweep.sbatch");
    crate::io::write_atomic(&f, text.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", f.display()))?;
    Ok(f)
}

/// `sbatch --parsable SCRIPT`; the job id.
pub fn submit(script: &Path) -> Result<String, String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(script)
        .output()
        .map_err(|e| {
            format!(
                "cannot run sbatch: {e} (is Slurm installed? use --no-submit to only write {})",
                script.display()
            )
        })?;
    if !out.status.success() {
        return Err(format!(
            "sbatch {} failed ({}): {}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(format!("sbatch printed no job id: '{}'", text.trim()));
    }
    Ok(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_compress_runs() {
        assert_eq!(id_ranges(&[0, 1, 2, 3, 5, 7, 8, 9]), "0-3,5,7-9");
        assert_eq!(id_ranges(&[4]), "4");
        assert_eq!(id_ranges(&[]), "");
    }

    #[test]
    fn the_script_runs_run_one_for_each_array_task() {
        let o = SlurmOptions {
            partition: Some("short".into()),
            time: Some("00:10:00".into()),
            throttle: Some(2),
            ctopt: Some("/opt/ctopt bin/ctopt".into()),
            ..Default::default()
        };
        let s = script(Path::new("/shared/sw"), &[0, 1, 4], &o).unwrap();
        assert!(s.contains("#SBATCH --array=0-1,4%2\n"), "{s}");
        assert!(s.contains("#SBATCH --partition=short\n"), "{s}");
        assert!(
            s.contains("#SBATCH --output=/shared/sw/slurm/%A_%a.out\n"),
            "{s}"
        );
        assert!(
            s.contains(
                "exec '/opt/ctopt bin/ctopt' sweep run-one '/shared/sw' \"$SLURM_ARRAY_TASK_ID\"\n"
            ),
            "{s}"
        );
        let bad = SlurmOptions {
            partition: Some("a b".into()),
            ..Default::default()
        };
        assert!(script(Path::new("/x"), &[0], &bad)
            .unwrap_err()
            .contains("--partition"));
    }
}
