//! MacMPEC problems (Leyffer's collection, AMPL models) with the collection's starting
//! points (AMPL's default 0 where none is given) and optimal values.
#![allow(missing_docs)]

use super::TestProblem;
use crate::residual;

const INF: f64 = f64::INFINITY;

residual!(linear Id, 1, |x, o| { o[0] = x[0]; });
residual!(linear Id2, 2, |x, o| { o[0] = x[0]; o[1] = x[1]; });
residual!(linear Id3, 3, |x, o| { o[0] = x[0]; o[1] = x[1]; o[2] = x[2]; });

residual!(Bard1F, 1, |x, o| {
    o[0] = (x[0] - 5.0) * (x[0] - 5.0) + (x[1] * 2.0 + 1.0) * (x[1] * 2.0 + 1.0);
});
residual!(linear Bard1Kkt, 1, |x, o| { o[0] = (x[1] - 1.0) * 2.0 - x[0] * 1.5 + x[2] - x[3] * 0.5 + x[4]; });
residual!(linear Bard1G, 3, |x, o| {
    o[0] = x[0] * 3.0 - x[1] - 3.0;
    o[1] = -x[0] + x[1] * 0.5 + 4.0;
    o[2] = -x[0] - x[1] + 7.0;
});
/// bard1: f* = 17.
pub fn bard1() -> TestProblem {
    let mut p = TestProblem::new("bard1", 17.0);
    let xy = p.vars(2, 0.0, INF, &[0.0, 0.0]);
    let l = p.vars(3, -INF, INF, &[0.0; 3]);
    p.cost(&[xy], Bard1F);
    p.con(&[xy, l], Bard1Kkt, 0.0, 0.0);
    p.comp(&[xy], Bard1G, &[l], Id3);
    p
}

residual!(Df1F, 1, |x, o| {
    o[0] = (x[0] - 1.0 - x[1]) * (x[0] - 1.0 - x[1]);
});
residual!(Df1C, 2, |x, o| {
    o[0] = x[0] * x[0] - 2.0;
    o[1] = (x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 1.0) * (x[1] - 1.0) - 3.0;
});
residual!(Df1G, 1, |x, o| {
    o[0] = x[1] - x[0] * x[0] + 1.0;
});
/// df1: f* = 0.
pub fn df1() -> TestProblem {
    let mut p = TestProblem::new("df1", 0.0);
    let x = p.vars(1, -1.0, 2.0, &[0.0]);
    let y = p.vars(1, 0.0, INF, &[0.0]);
    p.cost(&[x, y], Df1F);
    p.con(&[x, y], Df1C, -INF, 0.0);
    p.comp(&[x, y], Df1G, &[y], Id);
    p
}

residual!(GauvinF, 1, |x, o| {
    o[0] = x[0] * x[0] + (x[1] - 10.0) * (x[1] - 10.0);
});
residual!(linear GauvinG, 2, |x, o| {
    o[0] = (x[0] + x[1] * 2.0 - 30.0) * 4.0 + x[2];
    o[1] = -x[0] - x[1] + 20.0;
});
/// gauvin: f* = 20.
pub fn gauvin() -> TestProblem {
    let mut p = TestProblem::new("gauvin", 20.0);
    let x = p.vars(1, 0.0, 15.0, &[7.5]);
    let yu = p.vars(2, 0.0, INF, &[0.0, 1.0]);
    p.cost(&[x, yu], GauvinF);
    p.comp(&[x, yu], GauvinG, &[yu], Id2);
    p
}

residual!(DesilvaF, 1, |x, o| {
    o[0] = x[0] * x[0] - x[0] * 2.0 + x[1] * x[1] - x[1] * 2.0 + x[2] * x[2] + x[3] * x[3];
});
residual!(DesilvaKkt, 2, |x, o| {
    o[0] = x[2] * 2.0 - x[0] * 2.0 + (x[2] - 1.0) * x[4] * 2.0;
    o[1] = x[3] * 2.0 - x[1] * 2.0 + (x[3] - 1.0) * x[5] * 2.0;
});
residual!(DesilvaG, 2, |x, o| {
    o[0] = -((x[0] - 1.0) * (x[0] - 1.0)) + 0.25;
    o[1] = -((x[1] - 1.0) * (x[1] - 1.0)) + 0.25;
});
/// desilva: f* = -1.
pub fn desilva() -> TestProblem {
    let mut p = TestProblem::new("desilva", -1.0);
    let x = p.vars(2, 0.0, 2.0, &[0.0, 0.0]);
    let y = p.vars(2, -INF, INF, &[0.0, 0.0]);
    let l = p.vars(2, 0.0, INF, &[0.0, 0.0]);
    p.cost(&[x, y], DesilvaF);
    p.con(&[x, y, l], DesilvaKkt, 0.0, 0.0);
    p.comp(&[y], DesilvaG, &[l], Id2);
    p
}

residual!(Jr1F, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) + x[1] * x[1];
});
residual!(Jr2F, 1, |x, o| {
    o[0] = (x[1] - 1.0) * (x[1] - 1.0) + x[0] * x[0];
});
residual!(linear JrH, 1, |x, o| { o[0] = x[1] - x[0]; });
fn jr(name: &'static str, second: bool) -> TestProblem {
    let mut p = TestProblem::new(name, 0.5);
    let z1 = p.vars(1, -INF, INF, &[0.0]);
    let z2 = p.vars(1, 0.0, INF, &[0.0]);
    if second {
        p.cost(&[z1, z2], Jr2F);
    } else {
        p.cost(&[z1, z2], Jr1F);
    }
    p.comp(&[z2], Id, &[z1, z2], JrH);
    p
}
/// jr1: f* = 0.5.
pub fn jr1() -> TestProblem {
    jr("jr1", false)
}
/// jr2: f* = 0.5 (starts at the degenerate corner).
pub fn jr2() -> TestProblem {
    jr("jr2", true)
}

residual!(linear Kth1F, 1, |x, o| { o[0] = x[0] + x[1]; });
residual!(Kth2F, 1, |x, o| {
    o[0] = x[0] + (x[1] - 1.0) * (x[1] - 1.0);
});
residual!(Kth3F, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) * 0.5 + (x[1] - 1.0) * (x[1] - 1.0);
});
fn kth<R: crate::Residual + Clone>(name: &'static str, fstar: f64, f: R) -> TestProblem {
    let mut p = TestProblem::new(name, fstar);
    let z = p.vars(2, 0.0, INF, &[0.0, 1.0]);
    p.cost(&[z], f);
    p.comp(&[z.at(0)], Id, &[z.at(1)], Id);
    p
}
/// kth1: f* = 0, degenerate solution (0, 0).
pub fn kth1() -> TestProblem {
    let mut p = kth("kth1", 0.0, Kth1F);
    p.degenerate = true;
    p
}
/// kth2: f* = 0.
pub fn kth2() -> TestProblem {
    kth("kth2", 0.0, Kth2F)
}
/// kth3: f* = 0.5.
pub fn kth3() -> TestProblem {
    kth("kth3", 0.5, Kth3F)
}

residual!(Sch1F, 1, |x, o| {
    o[0] = (x[0] + 1.0) * (x[0] + 1.0) + (x[1] - 2.5) * (x[1] - 2.5) + (x[2] + 1.0) * (x[2] + 1.0);
});
residual!(Sch2F, 1, |x, o| {
    o[0] = (x[0] + 1.0) * (x[0] + 1.0) + x[1] * x[1] + (x[2] + 1.0) * (x[2] + 1.0) * 10.0;
});
residual!(SchG, 1, |x, o| {
    o[0] = -x[0].exp() + x[1] - x[2].exp();
});
fn scholtes12<R: crate::Residual + Clone>(name: &'static str, fstar: f64, f: R) -> TestProblem {
    let mut p = TestProblem::new(name, fstar);
    let x = p.vars(1, 0.0, INF, &[1.0]);
    let y = p.vars(2, -INF, INF, &[1.0, 1.0]);
    p.cost(&[x, y], f);
    p.con(&[y.at(1)], Id, 0.0, INF);
    p.comp(&[x, y], SchG, &[x], Id);
    p
}
/// scholtes1: f* = 2.
pub fn scholtes1() -> TestProblem {
    scholtes12("scholtes1", 2.0, Sch1F)
}
/// scholtes2: f* = 15.
pub fn scholtes2() -> TestProblem {
    scholtes12("scholtes2", 15.0, Sch2F)
}
residual!(Sch3F, 1, |x, o| {
    o[0] = ((x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 1.0) * (x[1] - 1.0)) * 0.5;
});
/// scholtes3: f* = 0.5, started next to the degenerate corner.
pub fn scholtes3() -> TestProblem {
    let mut p = TestProblem::new("scholtes3", 0.5);
    let x = p.vars(2, 0.0, INF, &[1e-4, 1e-4]);
    p.cost(&[x], Sch3F);
    p.comp(&[x.at(0)], Id, &[x.at(1)], Id);
    p
}
residual!(linear Sch4F, 1, |x, o| { o[0] = x[0] + x[1] - x[2]; });
residual!(linear Sch4C, 2, |x, o| { o[0] = -(x[0] * 4.0) + x[2]; o[1] = -(x[1] * 4.0) + x[2]; });
/// scholtes4: f* = 0 at the degenerate point (0, 0, 0) (not strongly stationary).
pub fn scholtes4() -> TestProblem {
    let mut p = TestProblem::new("scholtes4", 0.0);
    let z = p.vars(2, 0.0, INF, &[0.0, 1.0]);
    let z3 = p.vars(1, -INF, INF, &[0.0]);
    p.cost(&[z, z3], Sch4F);
    p.con(&[z, z3], Sch4C, -INF, 0.0);
    p.comp(&[z.at(0)], Id, &[z.at(1)], Id);
    p.degenerate = true;
    p
}
residual!(Sch5F, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 2.0) * (x[1] - 2.0) + (x[2] + 1.0) * (x[2] + 1.0);
});
/// scholtes5: f* = 1.
pub fn scholtes5() -> TestProblem {
    let mut p = TestProblem::new("scholtes5", 1.0);
    let z = p.vars(3, 0.0, INF, &[1.0; 3]);
    p.cost(&[z], Sch5F);
    p.comp(&[z.slice(0..2)], Id2, &[z.at(2), z.at(2)], Id2);
    p
}

residual!(Scale1F, 1, |x, o| {
    o[0] = (x[0] * 100.0 - 1.0) * (x[0] * 100.0 - 1.0) + (x[1] - 1.0) * (x[1] - 1.0);
});
residual!(Scale2F, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) * 100.0 + (x[1] - 1.0) * (x[1] - 1.0);
});
residual!(Scale4F, 1, |x, o| {
    o[0] =
        (x[0] * 100.0 - 1.0) * (x[0] * 100.0 - 1.0) + (x[1] * 100.0 - 1.0) * (x[1] * 100.0 - 1.0);
});
residual!(Scale5F, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) * 100.0 + (x[1] - 1.0) * (x[1] - 1.0) * 100.0;
});
fn scale<R: crate::Residual + Clone>(name: &'static str, fstar: f64, f: R) -> TestProblem {
    let mut p = TestProblem::new(name, fstar);
    let x = p.vars(2, -INF, INF, &[0.0, 0.0]);
    p.cost(&[x], f);
    p.comp(&[x.at(0)], Id, &[x.at(1)], Id);
    p
}
/// scale1: f* = 1.
pub fn scale1() -> TestProblem {
    scale("scale1", 1.0, Scale1F)
}
/// scale2: f* = 1.
pub fn scale2() -> TestProblem {
    scale("scale2", 1.0, Scale2F)
}
/// scale4: f* = 1.
pub fn scale4() -> TestProblem {
    scale("scale4", 1.0, Scale4F)
}
/// scale5: f* = 100.
pub fn scale5() -> TestProblem {
    scale("scale5", 100.0, Scale5F)
}

residual!(linear Ralph1F, 1, |x, o| { o[0] = x[0] * 2.0 - x[1]; });
/// ralph1: f* = 0 at the degenerate point (0, 0) (B- but not strongly stationary).
pub fn ralph1() -> TestProblem {
    let mut p = TestProblem::new("ralph1", 0.0);
    let x = p.vars(2, 0.0, INF, &[0.0, 0.0]);
    p.cost(&[x], Ralph1F);
    p.comp(&[x.at(1)], Id, &[x], JrH);
    p.degenerate = true;
    p
}
residual!(Ralph2F, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1] - x[0] * x[1] * 4.0;
});
/// ralph2: f* = 0 at the degenerate point (0, 0).
pub fn ralph2() -> TestProblem {
    let mut p = TestProblem::new("ralph2", 0.0);
    let x = p.vars(1, 0.0, INF, &[1.0]);
    let y = p.vars(1, -INF, INF, &[1.0]);
    p.cost(&[x, y], Ralph2F);
    p.comp(&[x], Id, &[y], Id);
    p.degenerate = true;
    p
}

/// All MacMPEC problems of the test set.
pub fn all() -> Vec<TestProblem> {
    vec![
        bard1(),
        df1(),
        gauvin(),
        desilva(),
        jr1(),
        jr2(),
        kth1(),
        kth2(),
        kth3(),
        scholtes1(),
        scholtes2(),
        scholtes3(),
        scholtes4(),
        scholtes5(),
        scale1(),
        scale2(),
        scale4(),
        scale5(),
        ralph1(),
        ralph2(),
    ]
}
