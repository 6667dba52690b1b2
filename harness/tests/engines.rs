//! The engine registry: every engine is listed and found by name, an unknown name is an error
//! naming the known ones, and replaying through the `Engine` trait gives what the engines' own
//! helper functions give.

use clap::Parser;
use harness::engines::{self, lcp, rapier, ReplayInput};
use harness::validate::cli::ValidateFlags;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    flags: ValidateFlags,
}

fn flags(args: &[&str]) -> ValidateFlags {
    Cli::try_parse_from(std::iter::once("validate").chain(args.iter().copied()))
        .unwrap()
        .flags
}

#[test]
fn the_registry_lists_both_engines_and_an_unknown_name_is_an_error_naming_them() {
    assert_eq!(engines::names(), ["lcp", "rapier"]);
    let all: Vec<_> = engines::all().iter().map(|e| e.name()).collect();
    assert_eq!(all, ["lcp", "rapier"]);
    for name in ["lcp", "rapier", " Rapier ", "LCP"] {
        let e = engines::by_name(name).unwrap();
        assert_eq!(e.name(), name.trim().to_ascii_lowercase());
    }
    assert_eq!(engines::by_name("lcp").unwrap().default_substeps(), 1);
    assert_eq!(engines::by_name("rapier").unwrap().default_substeps(), 4);
    let err = engines::by_name("bullet").unwrap_err();
    assert_eq!(
        err.to_string(),
        "unknown engine 'bullet' (known: lcp, rapier)"
    );
    // The command line and the regression suites report it in the same words.
    let e = flags(&["--engines", "lcp,bullet"]).options().unwrap_err();
    assert_eq!(e, "--engines: unknown engine 'bullet' (known: lcp, rapier)");
    let suite = "[defaults]\nengines = [\"mujoco\"]\n[[task]]\nname = \"t\"\nfile = \"t.toml\"\n";
    let e = harness::regress::Suite::parse(suite, std::path::Path::new("s.toml")).unwrap_err();
    assert!(
        e.contains("task 't': unknown engine 'mujoco' (known: lcp, rapier)"),
        "{e}"
    );
}

#[test]
fn command_line_engine_options_are_typed() {
    let o = flags(&[]).options().unwrap();
    let names: Vec<_> = o.engines.iter().map(|e| e.name()).collect();
    assert_eq!(names, ["lcp", "rapier"]);
    assert!(!o.explicit && o.substeps.is_none());
    let o = flags(&["--engines", "rapier,lcp,rapier", "--substeps", "3"])
        .options()
        .unwrap();
    let names: Vec<_> = o.engines.iter().map(|e| e.name()).collect();
    assert_eq!(names, ["rapier", "lcp"]);
    assert!(o.explicit && o.substeps == Some(3));
    assert!(flags(&["--engines", " , "]).options().is_err());
    assert_eq!(
        flags(&["--lcp-evaluation", "start"]).lcp_evaluation,
        lcp::EvaluationArg::Start
    );
    assert!(Cli::try_parse_from(["validate", "--lcp-evaluation", "middle"]).is_err());
}

/// The trait's replay is the helper functions' replay, number for number.
#[test]
fn replay_through_the_trait_equals_the_helpers() {
    let m = robots::builtin("brick").unwrap();
    let (q0, v0) = (vec![0.0, 0.1, 0.0], vec![0.0; 3]);
    let u: Vec<Vec<f64>> = (0..20)
        .map(|k| vec![if k < 10 { 8.0 } else { 0.0 }])
        .collect();
    let h = 0.02;
    let input = ReplayInput {
        q0: &q0,
        v0: &v0,
        inputs: &u,
        clutch: &[],
        h,
        steps: &[],
    };
    let by_trait = engines::by_name("lcp")
        .unwrap()
        .replay(&m, &input, 2)
        .unwrap();
    let (direct, _) = lcp::replay(&m, &q0, &v0, &u, h, 2, &lcp::default_stepper()).unwrap();
    assert_eq!(by_trait, direct);
    let by_trait = engines::by_name("rapier")
        .unwrap()
        .replay(&m, &input, 3)
        .unwrap();
    let settings = rapier::RapierSettings {
        substeps: 3,
        ..Default::default()
    };
    let direct = rapier::replay(&m, &q0, &v0, &u, h, &settings).unwrap();
    assert_eq!(by_trait, direct);
}
