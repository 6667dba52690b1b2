//! A solver error names the quantity: `ProgramBuilder::worst_violations` on a transcribed task
//! says which constraint family, knot and coordinate (or contact) is violated, and by how much.
//! The point brick is solved, then single coordinates of the solution are moved, so the
//! violated rows and their amounts are known exactly: moving `x` at knot k by d breaks the
//! kinematics rows `q_k-1 - q_k + h v_k` and `q_k - q_k+1 + h v_k+1` by d each, and nothing
//! else (the point mass's dynamics and its contact with flat ground do not depend on x).

use optimizer::builder::VarBlock;
use optimizer::mpcc::solve_mpcc;
use optimizer::transcription::{settings_for, Task, Transcription};
use optimizer::SqpStatus;

fn solved_brick() -> (Transcription, Vec<f64>) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/brick_pt.toml");
    let lt = Task::load(&path).unwrap();
    let tr = Transcription::with_guess(&lt).unwrap();
    let r = solve_mpcc(&tr.builder, &settings_for(&lt));
    assert_eq!(r.status(), SqpStatus::Optimal, "{}", r.sqp.message);
    assert!(tr.builder.max_violation(&r.x) < 1e-8);
    (tr, r.x)
}

fn at(b: VarBlock, i: usize) -> usize {
    b.start + i
}

#[test]
fn violations_name_the_family_the_knot_and_the_coordinate() {
    let (tr, x0) = solved_brick();
    let d = 0.1;

    // x (coordinate 0) at knot 15 moved by d.
    let mut x = x0.clone();
    x[at(tr.knots[15].q, 0)] += d;
    let worst = tr.builder.worst_violations(&x, 3);
    let mut names: Vec<&str> = worst[..2].iter().map(|v| v.what.as_str()).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "kinematics of interval 14 (knot 14 to 15), x",
            "kinematics of interval 15 (knot 15 to 16), x"
        ],
        "{worst:?}"
    );
    for v in &worst[..2] {
        assert!((v.amount - d).abs() < 1e-8, "{v}");
    }
    assert!(
        worst[2].amount < 1e-8,
        "nothing else is violated: {worst:?}"
    );
    assert_eq!(
        worst[0].to_string(),
        format!("{} by 1.00e-1", worst[0].what)
    );

    // The goal is held by bounds at the last knot: moving it breaks the bound, named.
    let last = tr.knots.len() - 1;
    let mut x = x0.clone();
    x[at(tr.knots[last].q, 0)] += d;
    let worst = tr.builder.worst_violations(&x, 3);
    let names: Vec<&str> = worst.iter().map(|v| v.what.as_str()).collect();
    assert!(names.contains(&"bound on q at knot 29, x"), "{worst:?}");

    // z (coordinate 1) at knot 10 pushed 0.01 m into the ground while the ground carries the
    // brick's weight: the pair phi _|_ lambda_z of contact `point` is violated by the depth.
    let mut x = x0.clone();
    x[at(tr.knots[10].q, 1)] = -0.01;
    let worst = tr.builder.worst_violations(&x, 6);
    let pair = worst
        .iter()
        .find(|v| v.what == "contact phi _|_ lambda_z at knot 10, point")
        .unwrap_or_else(|| panic!("{worst:?}"));
    assert!((pair.amount - 0.01).abs() < 1e-9, "{pair}");
    // A contact force variable below its bound names its component and contact.
    let mut x = x0;
    x[at(tr.knots[7].contact.unwrap(), 0)] = -1.0;
    let worst = tr.builder.worst_violations(&x, 1);
    assert_eq!(
        worst[0].what, "bound on lambda_z at knot 7, contact point",
        "{worst:?}"
    );
    assert!((worst[0].amount - 1.0).abs() < 1e-12);
}

#[test]
fn an_unfinished_solve_names_its_largest_violations() {
    // Two SQP iterations at eps = 0, with no piece or polish after them: the solve stops at
    // the iteration limit, not yet feasible, and the message lists the largest violations by
    // name.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/brick_pt.toml");
    let lt = Task::load(&path).unwrap();
    let tr = Transcription::with_guess(&lt).unwrap();
    let mut st = settings_for(&lt);
    st.sqp.max_iter = 2;
    st.eps_schedule = vec![0.0];
    st.piecewise = false;
    st.tightened_polish = false;
    st.branch_polish = false;
    let r = solve_mpcc(&tr.builder, &st);
    assert_ne!(r.status(), SqpStatus::Optimal);
    let msg = &r.sqp.message;
    let (_, list) = msg
        .split_once("largest violations: ")
        .unwrap_or_else(|| panic!("{msg}"));
    // Every named entry matches what worst_violations says at the returned point.
    let worst = tr.builder.worst_violations(&r.x, 3);
    assert!(!worst.is_empty());
    let expected: Vec<String> = worst.iter().map(|v| v.to_string()).collect();
    assert_eq!(list, expected.join(", "));
    assert!(
        worst
            .iter()
            .all(|v| v.what.contains(" at knot ") || v.what.contains("(knot ")),
        "{msg}"
    );
}

/// The linear rows of periodicity (eq. 39) and stride (eq. 40) are named too: moving a
/// coordinate of the last knot by d breaks its periodic row by d (and the dynamics around it);
/// x is free, so its 0.45 m advance breaks no periodic row, only the 0.5 m stride, by 0.05.
#[test]
fn periodic_and_stride_rows_are_named() {
    let text =
        "model = \"brick_pt\"\nknots = 10\njoint_limits = \"bounds\"\neffort_limits = false\n\
                [time]\nh = 0.05\n\n[initial]\nq = [0.0, 0.0]\n\n\
                [periodic]\nfree = [\"x\"]\nstride = { coordinate = \"x\", min = 0.5 }\n\n\
                [cost]\ninput = 1.0\n";
    let lt = Task::parse(text, "periodic.toml", std::path::Path::new(".")).unwrap();
    let tr = Transcription::with_guess(&lt).unwrap();
    let mut x = vec![0.0; tr.builder.num_vars()];
    // A steady slide at 1 m/s: every periodic row and the stride (0.45 m < 0.5 m) known.
    let last = tr.knots.len() - 1;
    for (k, kv) in tr.knots.iter().enumerate() {
        x[at(kv.q, 0)] = 0.05 * k as f64;
        x[at(kv.v, 0)] = 1.0;
    }
    let (dvz, dvx, dqz) = (0.25, 0.125, 0.0625);
    x[at(tr.knots[last].v, 1)] += dvz;
    x[at(tr.knots[last].v, 0)] += dvx;
    x[at(tr.knots[last].q, 1)] += dqz;
    let all = tr.builder.worst_violations(&x, usize::MAX);
    let find = |name: &str| {
        all.iter()
            .find(|v| v.what == name)
            .unwrap_or_else(|| panic!("no row named '{name}' in {all:?}"))
    };
    for (name, d) in [
        (
            "periodic (eq. 39): v z at the last knot against z at the first",
            dvz,
        ),
        (
            "periodic (eq. 39): v x at the last knot against x at the first",
            dvx,
        ),
        (
            "periodic (eq. 39): q z at the last knot against z at the first",
            dqz,
        ),
    ] {
        let v = find(name);
        assert!((v.amount - d).abs() < 1e-12, "{v}");
    }
    let stride = find("stride (eq. 40): x");
    assert!((stride.amount - 0.05).abs() < 1e-12, "{stride}");
    // x is free: no periodic row on q x.
    assert!(all
        .iter()
        .all(|v| !v.what.starts_with("periodic (eq. 39): q x")));
}
