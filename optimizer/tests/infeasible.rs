//! Locally infeasible problems must be reported as such, with the least infeasible point.
use optimizer::problems::hs;
use optimizer::*;

#[test]
fn infeasible_disk_is_reported() {
    let p = hs::infeasible_disk();
    let r = solve_mpcc(&p.builder, &MpccSettings::default());
    eprintln!(
        "{:?} x = {:?} infeas = {}",
        r.status(),
        r.x,
        r.sqp.residuals.infeasibility
    );
    assert_eq!(r.status(), SqpStatus::LocallyInfeasible);
    // Least l1 violation of {x1^2 + x2^2 <= 1, x1 >= 2} is 1, at (1, 0).
    assert!(
        (r.x[0] - 1.0).abs() < 1e-3 && r.x[1].abs() < 1e-3,
        "x = {:?}",
        r.x
    );
}

#[test]
fn infeasible_square_is_reported() {
    let p = hs::infeasible_square();
    let r = solve_mpcc(&p.builder, &MpccSettings::default());
    eprintln!("{:?} x = {:?}", r.status(), r.x);
    assert_eq!(r.status(), SqpStatus::LocallyInfeasible);
    assert!(r.x[0].abs() < 1e-3, "x = {:?}", r.x);
    assert!((r.sqp.residuals.infeasibility - 1.0).abs() < 1e-3);
}
