//! Hock-Schittkowski problems from their standard starting points.
mod common;
use optimizer::problems::hs;

macro_rules! hs_tests {
    ($($name:ident),* $(,)?) => { $( #[test] fn $name() { common::check(hs::$name()); } )* };
}

hs_tests!(
    hs006, hs007, hs010, hs011, hs012, hs014, hs015, hs018, hs021, hs022, hs023, hs027, hs028,
    hs035, hs039, hs040, hs042, hs043, hs048, hs049, hs050, hs051, hs052, hs053, hs060, hs071,
    hs076, hs077, hs078, hs079, hs080, hs100,
);

/// The non-monotone merit test (`SqpSettings::nonmonotone`) lets the merit rise for a few
/// iterations: every problem must still reach its published optimum from its start.
#[test]
fn every_problem_converges_with_the_nonmonotone_merit_test() {
    let mut st = optimizer::MpccSettings::default();
    st.sqp.nonmonotone = 4;
    for p in hs::all() {
        common::check_with(p, &st);
    }
}

/// The reduced interior point for the QPs (`QpMethod::Reduced`): every problem must reach its
/// published optimum as with Clarabel.
#[test]
fn every_problem_converges_with_the_reduced_qp_method() {
    let mut st = optimizer::MpccSettings::default();
    st.sqp.qp_method = optimizer::sqp::QpMethod::Reduced;
    for p in hs::all() {
        common::check_with(p, &st);
    }
}
