//! With feature `ipopt`: check that the system IPOPT has the C interface `src/ipopt.rs`
//! declares (3.11 to 3.13; 3.14 changed `Bool` and the option strings).
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_IPOPT").is_none() {
        return;
    }
    let out = std::process::Command::new("pkg-config")
        .args(["--modversion", "ipopt"])
        .output();
    let version = match out {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
        _ => panic!(
            "feature `ipopt`: `pkg-config --modversion ipopt` found no IPOPT \
             (Debian: apt-get install coinor-libipopt-dev)"
        ),
    };
    let minor: Option<(u32, u32)> = {
        let mut it = version.split('.').map(|p| p.parse::<u32>().ok());
        match (it.next().flatten(), it.next().flatten()) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        }
    };
    match minor {
        Some((3, m)) if (11..=13).contains(&m) => {}
        _ => panic!(
            "feature `ipopt`: IPOPT {version} found; optimizer/src/ipopt.rs declares the C \
             interface of IPOPT 3.11 to 3.13"
        ),
    }
}
