//! MacMPEC problems from the collection's starting points.
mod common;
use optimizer::problems::macmpec;

macro_rules! mpec_tests {
    ($($name:ident),* $(,)?) => { $( #[test] fn $name() { common::check(macmpec::$name()); } )* };
}

mpec_tests!(
    bard1, df1, gauvin, desilva, jr1, jr2, kth1, kth2, kth3, scholtes1, scholtes2, scholtes3,
    scholtes4, scholtes5, scale1, scale2, scale4, scale5, ralph1, ralph2,
);

/// The reduced interior point for the QPs (`QpMethod::Reduced`): every problem must reach its
/// published optimum as with Clarabel.
#[test]
fn every_problem_converges_with_the_reduced_qp_method() {
    let mut st = optimizer::MpccSettings::default();
    st.sqp.qp_method = optimizer::sqp::QpMethod::Reduced;
    for p in macmpec::all() {
        common::check_with(p, &st);
    }
}
