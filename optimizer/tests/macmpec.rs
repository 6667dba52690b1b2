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
