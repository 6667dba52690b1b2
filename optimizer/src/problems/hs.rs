//! Hock-Schittkowski problems (Hock & Schittkowski 1981) with their standard starting points
//! and published optima.
#![allow(missing_docs)]

use super::TestProblem;
use crate::residual;

const INF: f64 = f64::INFINITY;

fn sq<T: crate::Scalar>(a: T) -> T {
    a * a
}

residual!(Hs6F, 1, |x, o| {
    o[0] = sq(-x[0] + 1.0);
});
residual!(Hs6C, 1, |x, o| {
    o[0] = (x[1] - x[0] * x[0]) * 10.0;
});
/// HS6: f* = 0.
pub fn hs006() -> TestProblem {
    let mut p = TestProblem::new("hs006", 0.0);
    let x = p.vars(2, -INF, INF, &[-1.2, 1.0]);
    p.cost(&[x], Hs6F);
    p.con(&[x], Hs6C, 0.0, 0.0);
    p
}

residual!(Hs7F, 1, |x, o| {
    o[0] = (x[0] * x[0] + 1.0).ln() - x[1];
});
residual!(Hs7C, 1, |x, o| {
    o[0] = sq(x[0] * x[0] + 1.0) + x[1] * x[1] - 4.0;
});
/// HS7: f* = -sqrt(3).
pub fn hs007() -> TestProblem {
    let mut p = TestProblem::new("hs007", -(3.0f64).sqrt());
    let x = p.vars(2, -INF, INF, &[2.0, 2.0]);
    p.cost(&[x], Hs7F);
    p.con(&[x], Hs7C, 0.0, 0.0);
    p
}

residual!(linear Hs10F, 1, |x, o| { o[0] = x[0] - x[1]; });
residual!(Hs10C, 1, |x, o| {
    o[0] = x[0] * x[0] * (-3.0) + x[0] * x[1] * 2.0 - x[1] * x[1] + 1.0;
});
/// HS10: f* = -1.
pub fn hs010() -> TestProblem {
    let mut p = TestProblem::new("hs010", -1.0);
    let x = p.vars(2, -INF, INF, &[-10.0, 10.0]);
    p.cost(&[x], Hs10F);
    p.con(&[x], Hs10C, 0.0, INF);
    p
}

residual!(Hs11F, 1, |x, o| {
    o[0] = sq(x[0] - 5.0) + x[1] * x[1] - 25.0;
});
residual!(Hs11C, 1, |x, o| {
    o[0] = -(x[0] * x[0]) + x[1];
});
/// HS11: f* = -8.498464223.
pub fn hs011() -> TestProblem {
    let mut p = TestProblem::new("hs011", -8.498464223);
    let x = p.vars(2, -INF, INF, &[4.9, 0.1]);
    p.cost(&[x], Hs11F);
    p.con(&[x], Hs11C, 0.0, INF);
    p
}

residual!(Hs12F, 1, |x, o| {
    o[0] = x[0] * x[0] * 0.5 + x[1] * x[1] - x[0] * x[1] - x[0] * 7.0 - x[1] * 7.0;
});
residual!(Hs12C, 1, |x, o| {
    o[0] = -(x[0] * x[0] * 4.0) - x[1] * x[1] + 25.0;
});
/// HS12: f* = -30.
pub fn hs012() -> TestProblem {
    let mut p = TestProblem::new("hs012", -30.0);
    let x = p.vars(2, -INF, INF, &[0.0, 0.0]);
    p.cost(&[x], Hs12F);
    p.con(&[x], Hs12C, 0.0, INF);
    p
}

residual!(Hs14F, 1, |x, o| {
    o[0] = sq(x[0] - 2.0) + sq(x[1] - 1.0);
});
residual!(linear Hs14C1, 1, |x, o| { o[0] = x[0] - x[1] * 2.0 + 1.0; });
residual!(Hs14C2, 1, |x, o| {
    o[0] = -(x[0] * x[0]) * 0.25 - x[1] * x[1] + 1.0;
});
/// HS14: f* = 9 - 2.875 sqrt(7).
pub fn hs014() -> TestProblem {
    let mut p = TestProblem::new("hs014", 9.0 - 2.875 * 7f64.sqrt());
    let x = p.vars(2, -INF, INF, &[2.0, 2.0]);
    p.cost(&[x], Hs14F);
    p.con(&[x], Hs14C1, 0.0, 0.0);
    p.con(&[x], Hs14C2, 0.0, INF);
    p
}

residual!(Hs15F, 1, |x, o| {
    o[0] = sq(x[1] - x[0] * x[0]) * 100.0 + sq(-x[0] + 1.0);
});
residual!(Hs15C, 2, |x, o| {
    o[0] = x[0] * x[1] - 1.0;
    o[1] = x[0] + x[1] * x[1];
});
/// HS15: f* = 306.5.
pub fn hs015() -> TestProblem {
    let mut p = TestProblem::new("hs015", 306.5);
    let x = p.vars(2, -INF, INF, &[-2.0, 1.0]);
    p.builder.set_bounds_vec(x, &[-INF, -INF], &[0.5, INF]);
    p.cost(&[x], Hs15F);
    p.con(&[x], Hs15C, 0.0, INF);
    p
}

residual!(Hs18F, 1, |x, o| {
    o[0] = x[0] * x[0] * 0.01 + x[1] * x[1];
});
residual!(Hs18C, 2, |x, o| {
    o[0] = x[0] * x[1] - 25.0;
    o[1] = x[0] * x[0] + x[1] * x[1] - 25.0;
});
/// HS18: f* = 5.
pub fn hs018() -> TestProblem {
    let mut p = TestProblem::new("hs018", 5.0);
    let x = p.vars(2, 0.0, 50.0, &[2.0, 2.0]);
    p.builder.set_bounds_vec(x, &[2.0, 0.0], &[50.0, 50.0]);
    p.cost(&[x], Hs18F);
    p.con(&[x], Hs18C, 0.0, INF);
    p
}

residual!(Hs21F, 1, |x, o| {
    o[0] = x[0] * x[0] * 0.01 + x[1] * x[1] - 100.0;
});
residual!(linear Hs21C, 1, |x, o| { o[0] = x[0] * 10.0 - x[1] - 10.0; });
/// HS21: f* = -99.96.
pub fn hs021() -> TestProblem {
    let mut p = TestProblem::new("hs021", -99.96);
    let x = p.vars(2, 0.0, 0.0, &[-1.0, -1.0]);
    p.builder.set_bounds_vec(x, &[2.0, -50.0], &[50.0, 50.0]);
    p.cost(&[x], Hs21F);
    p.con(&[x], Hs21C, 0.0, INF);
    p
}

residual!(Hs22F, 1, |x, o| {
    o[0] = sq(x[0] - 2.0) + sq(x[1] - 1.0);
});
residual!(Hs22C, 2, |x, o| {
    o[0] = -x[0] - x[1] + 2.0;
    o[1] = -(x[0] * x[0]) + x[1];
});
/// HS22: f* = 1.
pub fn hs022() -> TestProblem {
    let mut p = TestProblem::new("hs022", 1.0);
    let x = p.vars(2, -INF, INF, &[2.0, 2.0]);
    p.cost(&[x], Hs22F);
    p.con(&[x], Hs22C, 0.0, INF);
    p
}

residual!(Hs23F, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1];
});
residual!(Hs23C, 5, |x, o| {
    o[0] = x[0] + x[1] - 1.0;
    o[1] = x[0] * x[0] + x[1] * x[1] - 1.0;
    o[2] = x[0] * x[0] * 9.0 + x[1] * x[1] - 9.0;
    o[3] = x[0] * x[0] - x[1];
    o[4] = x[1] * x[1] - x[0];
});
/// HS23: f* = 2.
pub fn hs023() -> TestProblem {
    let mut p = TestProblem::new("hs023", 2.0);
    let x = p.vars(2, -50.0, 50.0, &[3.0, 1.0]);
    p.cost(&[x], Hs23F);
    p.con(&[x], Hs23C, 0.0, INF);
    p
}

residual!(Hs27F, 1, |x, o| {
    o[0] = sq(x[0] - 1.0) * 0.01 + sq(x[1] - x[0] * x[0]);
});
residual!(Hs27C, 1, |x, o| {
    o[0] = x[0] + x[2] * x[2] + 1.0;
});
/// HS27: f* = 0.04.
pub fn hs027() -> TestProblem {
    let mut p = TestProblem::new("hs027", 0.04);
    let x = p.vars(3, -INF, INF, &[2.0, 2.0, 2.0]);
    p.cost(&[x], Hs27F);
    p.con(&[x], Hs27C, 0.0, 0.0);
    p
}

residual!(Hs28F, 1, |x, o| {
    o[0] = sq(x[0] + x[1]) + sq(x[1] + x[2]);
});
residual!(linear Hs28C, 1, |x, o| { o[0] = x[0] + x[1] * 2.0 + x[2] * 3.0 - 1.0; });
/// HS28: f* = 0.
pub fn hs028() -> TestProblem {
    let mut p = TestProblem::new("hs028", 0.0);
    let x = p.vars(3, -INF, INF, &[-4.0, 1.0, 1.0]);
    p.cost(&[x], Hs28F);
    p.con(&[x], Hs28C, 0.0, 0.0);
    p
}

residual!(Hs35F, 1, |x, o| {
    o[0] = -(x[0] * 8.0) - x[1] * 6.0 - x[2] * 4.0
        + 9.0
        + x[0] * x[0] * 2.0
        + x[1] * x[1] * 2.0
        + x[2] * x[2]
        + x[0] * x[1] * 2.0
        + x[0] * x[2] * 2.0;
});
residual!(linear Hs35C, 1, |x, o| { o[0] = -x[0] - x[1] - x[2] * 2.0 + 3.0; });
/// HS35: f* = 1/9.
pub fn hs035() -> TestProblem {
    let mut p = TestProblem::new("hs035", 1.0 / 9.0);
    let x = p.vars(3, 0.0, INF, &[0.5, 0.5, 0.5]);
    p.cost(&[x], Hs35F);
    p.con(&[x], Hs35C, 0.0, INF);
    p
}

residual!(linear Hs39F, 1, |x, o| { o[0] = -x[0]; });
residual!(Hs39C, 2, |x, o| {
    o[0] = x[1] - x[0] * x[0] * x[0] - x[2] * x[2];
    o[1] = x[0] * x[0] - x[1] - x[3] * x[3];
});
/// HS39: f* = -1.
pub fn hs039() -> TestProblem {
    let mut p = TestProblem::new("hs039", -1.0);
    let x = p.vars(4, -INF, INF, &[2.0; 4]);
    p.cost(&[x], Hs39F);
    p.con(&[x], Hs39C, 0.0, 0.0);
    p
}

residual!(Hs40F, 1, |x, o| {
    o[0] = -(x[0] * x[1] * x[2] * x[3]);
});
residual!(Hs40C, 3, |x, o| {
    o[0] = x[0] * x[0] * x[0] + x[1] * x[1] - 1.0;
    o[1] = x[0] * x[0] * x[3] - x[2];
    o[2] = x[3] * x[3] - x[1];
});
/// HS40: f* = -0.25.
pub fn hs040() -> TestProblem {
    let mut p = TestProblem::new("hs040", -0.25);
    let x = p.vars(4, -INF, INF, &[0.8; 4]);
    p.cost(&[x], Hs40F);
    p.con(&[x], Hs40C, 0.0, 0.0);
    p
}

residual!(Hs42F, 1, |x, o| {
    o[0] = sq(x[0] - 1.0) + sq(x[1] - 2.0) + sq(x[2] - 3.0) + sq(x[3] - 4.0);
});
residual!(Hs42C, 2, |x, o| {
    o[0] = x[0] - 2.0;
    o[1] = x[2] * x[2] + x[3] * x[3] - 2.0;
});
/// HS42: f* = 28 - 10 sqrt(2).
pub fn hs042() -> TestProblem {
    let mut p = TestProblem::new("hs042", 28.0 - 10.0 * 2f64.sqrt());
    let x = p.vars(4, -INF, INF, &[1.0; 4]);
    p.cost(&[x], Hs42F);
    p.con(&[x], Hs42C, 0.0, 0.0);
    p
}

residual!(Hs43F, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] * 2.0 + x[3] * x[3]
        - x[0] * 5.0
        - x[1] * 5.0
        - x[2] * 21.0
        + x[3] * 7.0;
});
residual!(Hs43C, 3, |x, o| {
    o[0] =
        -(x[0] * x[0]) - x[1] * x[1] - x[2] * x[2] - x[3] * x[3] - x[0] + x[1] - x[2] + x[3] + 8.0;
    o[1] =
        -(x[0] * x[0]) - x[1] * x[1] * 2.0 - x[2] * x[2] - x[3] * x[3] * 2.0 + x[0] + x[3] + 10.0;
    o[2] = -(x[0] * x[0]) * 2.0 - x[1] * x[1] - x[2] * x[2] - x[0] * 2.0 + x[1] + x[3] + 5.0;
});
/// HS43 (Rosen-Suzuki): f* = -44.
pub fn hs043() -> TestProblem {
    let mut p = TestProblem::new("hs043", -44.0);
    let x = p.vars(4, -INF, INF, &[0.0; 4]);
    p.cost(&[x], Hs43F);
    p.con(&[x], Hs43C, 0.0, INF);
    p
}

residual!(Hs48F, 1, |x, o| {
    o[0] = sq(x[0] - 1.0) + sq(x[1] - x[2]) + sq(x[3] - x[4]);
});
residual!(linear Hs48C, 2, |x, o| {
    o[0] = x[0] + x[1] + x[2] + x[3] + x[4] - 5.0;
    o[1] = x[2] - (x[3] + x[4]) * 2.0 + 3.0;
});
/// HS48: f* = 0.
pub fn hs048() -> TestProblem {
    let mut p = TestProblem::new("hs048", 0.0);
    let x = p.vars(5, -INF, INF, &[3.0, 5.0, -3.0, 2.0, -2.0]);
    p.cost(&[x], Hs48F);
    p.con(&[x], Hs48C, 0.0, 0.0);
    p
}

residual!(Hs49F, 1, |x, o| {
    o[0] = sq(x[0] - x[1]) + sq(x[2] - 1.0) + (x[3] - 1.0).powi(4) + (x[4] - 1.0).powi(6);
});
residual!(linear Hs49C, 2, |x, o| {
    o[0] = x[0] + x[1] + x[2] + x[3] * 4.0 - 7.0;
    o[1] = x[2] + x[4] * 5.0 - 6.0;
});
/// HS49: f* = 0.
pub fn hs049() -> TestProblem {
    let mut p = TestProblem::new("hs049", 0.0);
    let x = p.vars(5, -INF, INF, &[10.0, 7.0, 2.0, -3.0, 0.8]);
    p.cost(&[x], Hs49F);
    p.con(&[x], Hs49C, 0.0, 0.0);
    p
}

residual!(Hs50F, 1, |x, o| {
    o[0] = sq(x[0] - x[1]) + sq(x[1] - x[2]) + (x[2] - x[3]).powi(4) + sq(x[3] - x[4]);
});
residual!(linear Hs50C, 3, |x, o| {
    o[0] = x[0] + x[1] * 2.0 + x[2] * 3.0 - 6.0;
    o[1] = x[1] + x[2] * 2.0 + x[3] * 3.0 - 6.0;
    o[2] = x[2] + x[3] * 2.0 + x[4] * 3.0 - 6.0;
});
/// HS50: f* = 0.
pub fn hs050() -> TestProblem {
    let mut p = TestProblem::new("hs050", 0.0);
    let x = p.vars(5, -INF, INF, &[35.0, -31.0, 11.0, 5.0, -5.0]);
    p.cost(&[x], Hs50F);
    p.con(&[x], Hs50C, 0.0, 0.0);
    p
}

residual!(Hs51F, 1, |x, o| {
    o[0] = sq(x[0] - x[1]) + sq(x[1] + x[2] - 2.0) + sq(x[3] - 1.0) + sq(x[4] - 1.0);
});
residual!(linear Hs51C, 3, |x, o| {
    o[0] = x[0] + x[1] * 3.0 - 4.0;
    o[1] = x[2] + x[3] - x[4] * 2.0;
    o[2] = x[1] - x[4];
});
/// HS51: f* = 0.
pub fn hs051() -> TestProblem {
    let mut p = TestProblem::new("hs051", 0.0);
    let x = p.vars(5, -INF, INF, &[2.5, 0.5, 2.0, -1.0, 0.5]);
    p.cost(&[x], Hs51F);
    p.con(&[x], Hs51C, 0.0, 0.0);
    p
}

residual!(Hs52F, 1, |x, o| {
    o[0] = sq(x[0] * 4.0 - x[1]) + sq(x[1] + x[2] - 2.0) + sq(x[3] - 1.0) + sq(x[4] - 1.0);
});
residual!(linear Hs52C, 3, |x, o| {
    o[0] = x[0] + x[1] * 3.0;
    o[1] = x[2] + x[3] - x[4] * 2.0;
    o[2] = x[1] - x[4];
});
/// HS52: f* = 1859/349.
pub fn hs052() -> TestProblem {
    let mut p = TestProblem::new("hs052", 1859.0 / 349.0);
    let x = p.vars(5, -INF, INF, &[2.0; 5]);
    p.cost(&[x], Hs52F);
    p.con(&[x], Hs52C, 0.0, 0.0);
    p
}

/// HS53: f* = 176/43.
pub fn hs053() -> TestProblem {
    let mut p = TestProblem::new("hs053", 176.0 / 43.0);
    let x = p.vars(5, -10.0, 10.0, &[2.0; 5]);
    p.cost(&[x], Hs51F);
    p.con(&[x], Hs52C, 0.0, 0.0);
    p
}

residual!(Hs60F, 1, |x, o| {
    o[0] = sq(x[0] - 1.0) + sq(x[0] - x[1]) + (x[1] - x[2]).powi(4);
});
residual!(Hs60C, 1, |x, o| {
    o[0] = x[0] * (x[1] * x[1] + 1.0) + x[2].powi(4) - 4.0 - 3.0 * 2f64.sqrt();
});
/// HS60: f* = 0.0325682003.
pub fn hs060() -> TestProblem {
    let mut p = TestProblem::new("hs060", 0.0325682003);
    let x = p.vars(3, -10.0, 10.0, &[2.0; 3]);
    p.cost(&[x], Hs60F);
    p.con(&[x], Hs60C, 0.0, 0.0);
    p
}

residual!(Hs71F, 1, |x, o| {
    o[0] = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
});
residual!(Hs71C1, 1, |x, o| {
    o[0] = x[0] * x[1] * x[2] * x[3] - 25.0;
});
residual!(Hs71C2, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] - 40.0;
});
/// HS71: f* = 17.0140173.
pub fn hs071() -> TestProblem {
    let mut p = TestProblem::new("hs071", 17.0140173);
    let x = p.vars(4, 1.0, 5.0, &[1.0, 5.0, 5.0, 1.0]);
    p.cost(&[x], Hs71F);
    p.con(&[x], Hs71C1, 0.0, INF);
    p.con(&[x], Hs71C2, 0.0, 0.0);
    p
}

residual!(Hs76F, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1] * 0.5 + x[2] * x[2] + x[3] * x[3] * 0.5 - x[0] * x[2]
        + x[2] * x[3]
        - x[0]
        - x[1] * 3.0
        + x[2]
        - x[3];
});
residual!(linear Hs76C, 3, |x, o| {
    o[0] = -x[0] - x[1] * 2.0 - x[2] - x[3] + 5.0;
    o[1] = -(x[0] * 3.0) - x[1] - x[2] * 2.0 + x[3] + 4.0;
    o[2] = x[1] + x[2] * 4.0 - 1.5;
});
/// HS76: f* = -4.681818181.
pub fn hs076() -> TestProblem {
    let mut p = TestProblem::new("hs076", -4.681818181);
    let x = p.vars(4, 0.0, INF, &[0.5; 4]);
    p.cost(&[x], Hs76F);
    p.con(&[x], Hs76C, 0.0, INF);
    p
}

residual!(Hs77F, 1, |x, o| {
    o[0] = sq(x[0] - 1.0)
        + sq(x[0] - x[1])
        + sq(x[2] - 1.0)
        + (x[3] - 1.0).powi(4)
        + (x[4] - 1.0).powi(6);
});
residual!(Hs77C, 2, |x, o| {
    o[0] = x[0] * x[0] * x[3] + (x[3] - x[4]).sin() - 2.0 * 2f64.sqrt();
    o[1] = x[1] + x[2].powi(4) * x[3] * x[3] - 8.0 - 2f64.sqrt();
});
/// HS77: f* = 0.24150513.
pub fn hs077() -> TestProblem {
    let mut p = TestProblem::new("hs077", 0.24150513);
    let x = p.vars(5, -INF, INF, &[2.0; 5]);
    p.cost(&[x], Hs77F);
    p.con(&[x], Hs77C, 0.0, 0.0);
    p
}

residual!(Hs78F, 1, |x, o| {
    o[0] = x[0] * x[1] * x[2] * x[3] * x[4];
});
residual!(Hs78C, 3, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[4] * x[4] - 10.0;
    o[1] = x[1] * x[2] - x[3] * x[4] * 5.0;
    o[2] = x[0] * x[0] * x[0] + x[1] * x[1] * x[1] + 1.0;
});
/// HS78: f* = -2.91970041.
pub fn hs078() -> TestProblem {
    let mut p = TestProblem::new("hs078", -2.91970041);
    let x = p.vars(5, -INF, INF, &[-2.0, 1.5, 2.0, -1.0, -1.0]);
    p.cost(&[x], Hs78F);
    p.con(&[x], Hs78C, 0.0, 0.0);
    p
}

residual!(Hs79F, 1, |x, o| {
    o[0] = sq(x[0] - 1.0)
        + sq(x[0] - x[1])
        + sq(x[1] - x[2])
        + (x[2] - x[3]).powi(4)
        + (x[3] - x[4]).powi(4);
});
residual!(Hs79C, 3, |x, o| {
    o[0] = x[0] + x[1] * x[1] + x[2] * x[2] * x[2] - 2.0 - 3.0 * 2f64.sqrt();
    o[1] = x[1] - x[2] * x[2] + x[3] + 2.0 - 2.0 * 2f64.sqrt();
    o[2] = x[0] * x[4] - 2.0;
});
/// HS79: f* = 0.0787768209.
pub fn hs079() -> TestProblem {
    let mut p = TestProblem::new("hs079", 0.0787768209);
    let x = p.vars(5, -INF, INF, &[2.0; 5]);
    p.cost(&[x], Hs79F);
    p.con(&[x], Hs79C, 0.0, 0.0);
    p
}

residual!(Hs80F, 1, |x, o| {
    o[0] = (x[0] * x[1] * x[2] * x[3] * x[4]).exp();
});
/// HS80: f* = 0.0539498478.
pub fn hs080() -> TestProblem {
    let mut p = TestProblem::new("hs080", 0.0539498478);
    let x = p.vars(5, -INF, INF, &[-2.0, 2.0, 2.0, -1.0, -1.0]);
    p.builder.set_bounds_vec(
        x,
        &[-2.3, -2.3, -3.2, -3.2, -3.2],
        &[2.3, 2.3, 3.2, 3.2, 3.2],
    );
    p.cost(&[x], Hs80F);
    p.con(&[x], Hs78C, 0.0, 0.0);
    p
}

residual!(Hs100F, 1, |x, o| {
    o[0] = sq(x[0] - 10.0)
        + sq(x[1] - 12.0) * 5.0
        + x[2].powi(4)
        + sq(x[3] - 11.0) * 3.0
        + x[4].powi(6) * 10.0
        + x[5] * x[5] * 7.0
        + x[6].powi(4)
        - x[5] * x[6] * 4.0
        - x[5] * 10.0
        - x[6] * 8.0;
});
residual!(Hs100C, 4, |x, o| {
    o[0] =
        -(x[0] * x[0] * 2.0) - x[1].powi(4) * 3.0 - x[2] - x[3] * x[3] * 4.0 - x[4] * 5.0 + 127.0;
    o[1] = -(x[0] * 7.0) - x[1] * 3.0 - x[2] * x[2] * 10.0 - x[3] + x[4] + 282.0;
    o[2] = -(x[0] * 23.0) - x[1] * x[1] - x[5] * x[5] * 6.0 + x[6] * 8.0 + 196.0;
    o[3] = -(x[0] * x[0] * 4.0) - x[1] * x[1] + x[0] * x[1] * 3.0 - x[2] * x[2] * 2.0 - x[5] * 5.0
        + x[6] * 11.0;
});
/// HS100: f* = 680.6300573.
pub fn hs100() -> TestProblem {
    let mut p = TestProblem::new("hs100", 680.6300573);
    let x = p.vars(7, -INF, INF, &[1.0, 2.0, 0.0, 4.0, 0.0, 1.0, 1.0]);
    p.cost(&[x], Hs100F);
    p.con(&[x], Hs100C, 0.0, INF);
    p
}

/// All HS problems of the test set.
pub fn all() -> Vec<TestProblem> {
    vec![
        hs006(),
        hs007(),
        hs010(),
        hs011(),
        hs012(),
        hs014(),
        hs015(),
        hs018(),
        hs021(),
        hs022(),
        hs023(),
        hs027(),
        hs028(),
        hs035(),
        hs039(),
        hs040(),
        hs042(),
        hs043(),
        hs048(),
        hs049(),
        hs050(),
        hs051(),
        hs052(),
        hs053(),
        hs060(),
        hs071(),
        hs076(),
        hs077(),
        hs078(),
        hs079(),
        hs080(),
        hs100(),
    ]
}

residual!(Inf1F, 1, |x, o| {
    o[0] = x[0] + x[1];
});
residual!(Inf1C, 2, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
    o[1] = x[0] - 2.0;
});
/// Locally infeasible: `x1^2 + x2^2 <= 1` and `x1 >= 2` (least violation at `(1, 0)`).
pub fn infeasible_disk() -> TestProblem {
    let mut p = TestProblem::new("infeasible_disk", f64::NAN);
    let x = p.vars(2, -INF, INF, &[0.0, 0.5]);
    p.cost(&[x], Inf1F);
    p.builder
        .add_constraint(&[x], Inf1C, &[-INF, 0.0], &[0.0, INF]);
    p
}

residual!(Inf2C, 1, |x, o| {
    o[0] = x[0] * x[0] + 1.0;
});
residual!(linear Inf2F, 1, |x, o| { o[0] = x[0]; });
/// Locally infeasible: `x^2 + 1 <= 0` (least violation at `x = 0`).
pub fn infeasible_square() -> TestProblem {
    let mut p = TestProblem::new("infeasible_square", f64::NAN);
    let x = p.vars(1, -INF, INF, &[3.0]);
    p.cost(&[x], Inf2F);
    p.builder.add_constraint(&[x], Inf2C, &[-INF], &[0.0]);
    p
}
