//! IPOPT on any [`Nlp`], for side-by-side comparisons on identical problems
//! (feature `ipopt`; needs the system library, e.g. Debian's `coinor-libipopt-dev`).
//!
//! The binding is IPOPT's own C interface (`IpStdCInterface.h`, stable since 3.x: eight
//! functions), declared here by hand: the Rust crates for IPOPT either build IPOPT from source
//! or generate the binding with bindgen (libclang), both heavier than the binding itself.
//! IPOPT sees the same callbacks our SQP does: values, the sparse Jacobian and the exact
//! Lagrangian Hessian from [`Nlp`], with the same sign convention (`L = sigma f + lambda' c`).
//!
//! IPOPT 3.11 to 3.13 only: 3.14 made the C interface's `Bool` a C `bool` and its strings
//! `const char*`. The build script checks the version with pkg-config.

use crate::nlp::Nlp;
use std::ffi::{c_char, c_int, c_void, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

type Number = f64;
type Index = c_int;
type Bool = c_int;

#[repr(C)]
struct IpoptProblemInfo {
    _private: [u8; 0],
}
type IpoptProblem = *mut IpoptProblemInfo;

type EvalF = extern "C" fn(Index, *mut Number, Bool, *mut Number, *mut c_void) -> Bool;
type EvalGradF = extern "C" fn(Index, *mut Number, Bool, *mut Number, *mut c_void) -> Bool;
type EvalG = extern "C" fn(Index, *mut Number, Bool, Index, *mut Number, *mut c_void) -> Bool;
type EvalJacG = extern "C" fn(
    Index,
    *mut Number,
    Bool,
    Index,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    *mut c_void,
) -> Bool;
type EvalH = extern "C" fn(
    Index,
    *mut Number,
    Bool,
    Number,
    Index,
    *mut Number,
    Bool,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    *mut c_void,
) -> Bool;
type IntermediateCb = extern "C" fn(
    Index,
    Index,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Index,
    *mut c_void,
) -> Bool;

#[link(name = "ipopt")]
extern "C" {
    fn CreateIpoptProblem(
        n: Index,
        x_l: *mut Number,
        x_u: *mut Number,
        m: Index,
        g_l: *mut Number,
        g_u: *mut Number,
        nele_jac: Index,
        nele_hess: Index,
        index_style: Index,
        eval_f: EvalF,
        eval_g: EvalG,
        eval_grad_f: EvalGradF,
        eval_jac_g: EvalJacG,
        eval_h: EvalH,
    ) -> IpoptProblem;
    fn FreeIpoptProblem(p: IpoptProblem);
    fn AddIpoptStrOption(p: IpoptProblem, key: *mut c_char, val: *mut c_char) -> Bool;
    fn AddIpoptNumOption(p: IpoptProblem, key: *mut c_char, val: Number) -> Bool;
    fn AddIpoptIntOption(p: IpoptProblem, key: *mut c_char, val: Index) -> Bool;
    fn SetIntermediateCallback(p: IpoptProblem, cb: IntermediateCb) -> Bool;
    fn IpoptSolve(
        p: IpoptProblem,
        x: *mut Number,
        g: *mut Number,
        obj_val: *mut Number,
        mult_g: *mut Number,
        mult_x_l: *mut Number,
        mult_x_u: *mut Number,
        user_data: *mut c_void,
    ) -> c_int;
}

/// IPOPT's `ApplicationReturnStatus`, as it reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum IpoptStatus {
    SolveSucceeded,
    SolvedToAcceptableLevel,
    InfeasibleProblemDetected,
    SearchDirectionBecomesTooSmall,
    DivergingIterates,
    UserRequestedStop,
    FeasiblePointFound,
    MaximumIterationsExceeded,
    RestorationFailed,
    ErrorInStepComputation,
    MaximumCpuTimeExceeded,
    NotEnoughDegreesOfFreedom,
    InvalidProblemDefinition,
    InvalidOption,
    InvalidNumberDetected,
    /// Any other (exception, memory, internal error), with IPOPT's code.
    Failure(i32),
}

impl IpoptStatus {
    fn from_code(c: c_int) -> Self {
        use IpoptStatus::*;
        match c {
            0 => SolveSucceeded,
            1 => SolvedToAcceptableLevel,
            2 => InfeasibleProblemDetected,
            3 => SearchDirectionBecomesTooSmall,
            4 => DivergingIterates,
            5 => UserRequestedStop,
            6 => FeasiblePointFound,
            -1 => MaximumIterationsExceeded,
            -2 => RestorationFailed,
            -3 => ErrorInStepComputation,
            -4 => MaximumCpuTimeExceeded,
            -10 => NotEnoughDegreesOfFreedom,
            -11 => InvalidProblemDefinition,
            -12 => InvalidOption,
            -13 => InvalidNumberDetected,
            other => Failure(other),
        }
    }
    /// The same reason in the SQP's terms (for plan files): converged to the tolerance is
    /// optimal (of the NLP IPOPT solved, the relaxed one at eps > 0), to the acceptable level
    /// acceptable, an infeasibility detected locally infeasible, the limits the limits, the
    /// rest a numerical failure.
    pub fn as_sqp_status(self) -> crate::SqpStatus {
        use crate::SqpStatus as S;
        match self {
            IpoptStatus::SolveSucceeded => S::Optimal,
            IpoptStatus::SolvedToAcceptableLevel => S::Acceptable,
            IpoptStatus::InfeasibleProblemDetected => S::LocallyInfeasible,
            IpoptStatus::MaximumIterationsExceeded => S::IterationLimit,
            IpoptStatus::MaximumCpuTimeExceeded => S::TimeLimit,
            _ => S::NumericalFailure,
        }
    }

    /// Whether IPOPT converged (to its tolerance or its acceptable level).
    pub fn converged(self) -> bool {
        matches!(
            self,
            IpoptStatus::SolveSucceeded | IpoptStatus::SolvedToAcceptableLevel
        )
    }
}

/// IPOPT options set by [`solve_ipopt`]; everything else is IPOPT's default.
#[derive(Clone, Debug)]
pub struct IpoptSettings {
    /// `tol`, IPOPT's scaled KKT tolerance. Default `1e-6` (our SQP's default).
    pub tol: f64,
    /// `max_iter`. Default 3000 (IPOPT's own).
    pub max_iter: usize,
    /// `max_cpu_time` in seconds. Default 600.
    pub max_cpu_time: f64,
    /// `print_level` (0 silent .. 12). Default 0.
    pub print_level: i32,
    /// `mu_init`, the first barrier parameter. Default `0.1` (IPOPT's own); a warm start
    /// from a nearby solution wants it small.
    pub mu_init: f64,
    /// `warm_start_init_point`: start from the given multipliers too. Default false.
    pub warm_start: bool,
}

impl Default for IpoptSettings {
    fn default() -> Self {
        Self {
            tol: 1e-6,
            max_iter: 3000,
            max_cpu_time: 600.0,
            print_level: 0,
            mu_init: 0.1,
            warm_start: false,
        }
    }
}

/// The outcome of one IPOPT solve.
#[derive(Clone, Debug)]
pub struct IpoptResult {
    pub status: IpoptStatus,
    pub x: Vec<f64>,
    /// Constraint multipliers (`L = f + lambda' c`, as [`Nlp`]).
    pub lambda: Vec<f64>,
    /// Bound multipliers (lower, upper), for a warm start.
    pub z_lower: Vec<f64>,
    pub z_upper: Vec<f64>,
    pub objective: f64,
    /// IPOPT iterations (the last iteration number its callback saw).
    pub iterations: usize,
    /// Wall time of the solve (s).
    pub time: f64,
    /// Seconds of it spent in our function and derivative callbacks.
    pub eval_time: f64,
}

/// Why IPOPT could not be started on a problem.
#[derive(Debug, thiserror::Error)]
pub enum IpoptError {
    #[error("IPOPT rejected the problem ({0})")]
    Create(String),
    #[error("IPOPT rejected option {0}")]
    Option(String),
    #[error("a starting point of length {got} for a problem with {n} variables")]
    StartLength { got: usize, n: usize },
    #[error("warm-start multipliers of lengths {got:?} (constraints, lower and upper bounds); the problem needs {want:?}")]
    MultiplierLength { got: [usize; 3], want: [usize; 3] },
}

struct Ctx<'a> {
    nlp: &'a dyn Nlp,
    jac: &'a [(usize, usize)],
    hess: &'a [(usize, usize)],
    eval_time: f64,
    iterations: usize,
}

/// `len` values at `p` as a slice: empty for `len == 0` (IPOPT may pass null then), `None`
/// for a null pointer with `len > 0`.
unsafe fn slice<'s>(p: *const Number, len: Index) -> Option<&'s [f64]> {
    match (len.max(0) as usize, p.is_null()) {
        (0, _) => Some(&[]),
        (_, true) => None,
        (n, false) => Some(std::slice::from_raw_parts(p, n)),
    }
}

/// The mutable counterpart of [`slice`].
unsafe fn slice_mut<'s>(p: *mut Number, len: Index) -> Option<&'s mut [f64]> {
    match (len.max(0) as usize, p.is_null()) {
        (0, _) => Some(&mut []),
        (_, true) => None,
        (n, false) => Some(std::slice::from_raw_parts_mut(p, n)),
    }
}

/// The callback's context, or `None` for a null pointer.
unsafe fn context<'c, 'a>(ud: *mut c_void) -> Option<&'c mut Ctx<'a>> {
    (!ud.is_null()).then(|| &mut *(ud as *mut Ctx<'a>))
}

/// Runs `f` timed, turning a panic or a non-finite result into IPOPT's `FALSE`.
fn guarded(ctx_time: &mut f64, f: impl FnOnce() -> bool) -> Bool {
    let t = Instant::now();
    let ok = catch_unwind(AssertUnwindSafe(f)).unwrap_or(false);
    *ctx_time += t.elapsed().as_secs_f64();
    ok as Bool
}

/// The body of every value callback: `f` fills the `len` values at `out` from `x` (`n`
/// values), timed; IPOPT's `FALSE` for a null pointer, a panic or a non-finite value.
fn eval_into(
    ud: *mut c_void,
    x: *const Number,
    n: Index,
    out: *mut Number,
    len: Index,
    f: impl FnOnce(&dyn Nlp, &[f64], &mut [f64]),
) -> Bool {
    let (Some(ctx), Some(x), Some(out)) =
        (unsafe { context(ud) }, unsafe { slice(x, n) }, unsafe {
            slice_mut(out, len)
        })
    else {
        return 0;
    };
    let nlp = ctx.nlp;
    guarded(&mut ctx.eval_time, || {
        f(nlp, x, out);
        out.iter().all(|v| v.is_finite())
    })
}

extern "C" fn eval_f(
    n: Index,
    x: *mut Number,
    _new: Bool,
    obj: *mut Number,
    ud: *mut c_void,
) -> Bool {
    eval_into(ud, x, n, obj, 1, |nlp, x, o| o[0] = nlp.objective(x))
}

extern "C" fn eval_grad_f(
    n: Index,
    x: *mut Number,
    _new: Bool,
    g: *mut Number,
    ud: *mut c_void,
) -> Bool {
    eval_into(ud, x, n, g, n, |nlp, x, g| nlp.gradient(x, g))
}

extern "C" fn eval_g(
    n: Index,
    x: *mut Number,
    _new: Bool,
    m: Index,
    g: *mut Number,
    ud: *mut c_void,
) -> Bool {
    eval_into(ud, x, n, g, m, |nlp, x, g| nlp.constraints(x, g))
}

/// IPOPT's first call of the Jacobian and Hessian callbacks asks for the sparsity pattern.
unsafe fn fill_structure(
    pattern: &[(usize, usize)],
    nele: Index,
    irow: *mut Index,
    jcol: *mut Index,
) -> Bool {
    if nele.max(0) as usize != pattern.len() {
        return 0;
    }
    if pattern.is_empty() {
        return 1;
    }
    if irow.is_null() || jcol.is_null() {
        return 0;
    }
    let r = std::slice::from_raw_parts_mut(irow, pattern.len());
    let c = std::slice::from_raw_parts_mut(jcol, pattern.len());
    for (k, &(i, j)) in pattern.iter().enumerate() {
        r[k] = i as Index;
        c[k] = j as Index;
    }
    1
}

extern "C" fn eval_jac_g(
    n: Index,
    x: *mut Number,
    _new: Bool,
    _m: Index,
    nele: Index,
    irow: *mut Index,
    jcol: *mut Index,
    values: *mut Number,
    ud: *mut c_void,
) -> Bool {
    let Some(ctx) = (unsafe { context(ud) }) else {
        return 0;
    };
    if values.is_null() {
        return unsafe { fill_structure(ctx.jac, nele, irow, jcol) };
    }
    eval_into(ud, x, n, values, nele, |nlp, x, v| {
        nlp.jacobian_values(x, v)
    })
}

extern "C" fn eval_h(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    sigma: Number,
    m: Index,
    lambda: *mut Number,
    _new_lambda: Bool,
    nele: Index,
    irow: *mut Index,
    jcol: *mut Index,
    values: *mut Number,
    ud: *mut c_void,
) -> Bool {
    let Some(ctx) = (unsafe { context(ud) }) else {
        return 0;
    };
    if values.is_null() {
        return unsafe { fill_structure(ctx.hess, nele, irow, jcol) };
    }
    let Some(lam) = (unsafe { slice(lambda, m) }) else {
        return 0;
    };
    eval_into(ud, x, n, values, nele, |nlp, x, v| {
        nlp.hessian_values(x, sigma, lam, v)
    })
}

extern "C" fn intermediate(
    _mode: Index,
    iter: Index,
    _obj: Number,
    _inf_pr: Number,
    _inf_du: Number,
    _mu: Number,
    _d_norm: Number,
    _reg: Number,
    _alpha_du: Number,
    _alpha_pr: Number,
    _ls: Index,
    ud: *mut c_void,
) -> Bool {
    if let Some(ctx) = unsafe { context(ud) } {
        ctx.iterations = iter.max(0) as usize;
    }
    1
}

fn cstr(s: &str) -> CString {
    CString::new(s).expect("option names have no NUL")
}

/// Debian's IPOPT factorises with sequential MUMPS, whose stand-in MPI layer is not
/// reentrant: two solves at once in one process abort it. Solves are serialised here.
static SOLVE_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Solves `nlp` with IPOPT from `x0` (the problem's own starting point when `None`);
/// `multipliers` (constraint, lower bound, upper bound) are used with
/// [`IpoptSettings::warm_start`].
pub fn solve_ipopt(
    nlp: &dyn Nlp,
    x0: Option<&[f64]>,
    multipliers: Option<(&[f64], &[f64], &[f64])>,
    settings: &IpoptSettings,
) -> Result<IpoptResult, IpoptError> {
    let _one_at_a_time = SOLVE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let (n, m) = (nlp.n(), nlp.m());
    let (mut xl, mut xu) = (vec![0.0; n], vec![0.0; n]);
    let (mut cl, mut cu) = (vec![0.0; m], vec![0.0; m]);
    nlp.variable_bounds(&mut xl, &mut xu);
    nlp.constraint_bounds(&mut cl, &mut cu);
    // IPOPT reads |bound| >= 1e19 as infinite.
    for b in xl.iter_mut().chain(cl.iter_mut()) {
        *b = b.max(-1e20);
    }
    for b in xu.iter_mut().chain(cu.iter_mut()) {
        *b = b.min(1e20);
    }
    let mut x = vec![0.0; n];
    match x0 {
        Some(s) if s.len() != n => return Err(IpoptError::StartLength { got: s.len(), n }),
        Some(s) => x.copy_from_slice(s),
        None => nlp.initial_point(&mut x),
    }
    let mut ctx = Ctx {
        nlp,
        jac: nlp.jacobian_structure(),
        hess: nlp.hessian_structure(),
        eval_time: 0.0,
        iterations: 0,
    };
    let problem = unsafe {
        CreateIpoptProblem(
            n as Index,
            xl.as_mut_ptr(),
            xu.as_mut_ptr(),
            m as Index,
            cl.as_mut_ptr(),
            cu.as_mut_ptr(),
            ctx.jac.len() as Index,
            ctx.hess.len() as Index,
            0,
            eval_f,
            eval_g,
            eval_grad_f,
            eval_jac_g,
            eval_h,
        )
    };
    if problem.is_null() {
        return Err(IpoptError::Create(format!(
            "{n} variables, {m} constraints, {} Jacobian entries: IPOPT needs at least one \
             variable, and Jacobian entries when there are constraints",
            ctx.jac.len()
        )));
    }
    // Frees the problem on every path out of this function.
    struct Owned(IpoptProblem);
    impl Drop for Owned {
        fn drop(&mut self) {
            unsafe { FreeIpoptProblem(self.0) }
        }
    }
    let owned = Owned(problem);
    let num = |k: &str, v: f64| -> Result<(), IpoptError> {
        let ok = unsafe { AddIpoptNumOption(owned.0, cstr(k).as_ptr() as *mut c_char, v) };
        (ok != 0)
            .then_some(())
            .ok_or_else(|| IpoptError::Option(format!("{k} = {v}")))
    };
    let int = |k: &str, v: i32| -> Result<(), IpoptError> {
        let ok = unsafe { AddIpoptIntOption(owned.0, cstr(k).as_ptr() as *mut c_char, v) };
        (ok != 0)
            .then_some(())
            .ok_or_else(|| IpoptError::Option(format!("{k} = {v}")))
    };
    let string = |k: &str, v: &str| -> Result<(), IpoptError> {
        let ok = unsafe {
            AddIpoptStrOption(
                owned.0,
                cstr(k).as_ptr() as *mut c_char,
                cstr(v).as_ptr() as *mut c_char,
            )
        };
        (ok != 0)
            .then_some(())
            .ok_or_else(|| IpoptError::Option(format!("{k} = {v}")))
    };
    num("tol", settings.tol)?;
    int("max_iter", settings.max_iter.min(i32::MAX as usize) as i32)?;
    num("max_cpu_time", settings.max_cpu_time)?;
    int("print_level", settings.print_level)?;
    num("mu_init", settings.mu_init)?;
    string("sb", "yes")?;
    let (mut lam, mut zl, mut zu) = (vec![0.0; m], vec![0.0; n], vec![0.0; n]);
    if let (true, Some((l, a, b))) = (settings.warm_start, multipliers) {
        if l.len() != m || a.len() != n || b.len() != n {
            return Err(IpoptError::MultiplierLength {
                got: [l.len(), a.len(), b.len()],
                want: [m, n, n],
            });
        }
        string("warm_start_init_point", "yes")?;
        // IPOPT's defaults (1e-3) push a warm start back into the interior, undoing it.
        num("warm_start_bound_push", 1e-9)?;
        num("warm_start_slack_bound_push", 1e-9)?;
        num("warm_start_mult_bound_push", 1e-9)?;
        lam.copy_from_slice(l);
        zl.copy_from_slice(a);
        zu.copy_from_slice(b);
    }
    unsafe { SetIntermediateCallback(owned.0, intermediate) };
    let mut obj = f64::NAN;
    let t0 = Instant::now();
    let code = unsafe {
        IpoptSolve(
            owned.0,
            x.as_mut_ptr(),
            std::ptr::null_mut(),
            &mut obj,
            lam.as_mut_ptr(),
            zl.as_mut_ptr(),
            zu.as_mut_ptr(),
            &mut ctx as *mut Ctx as *mut c_void,
        )
    };
    let time = t0.elapsed().as_secs_f64();
    drop(owned);
    Ok(IpoptResult {
        status: IpoptStatus::from_code(code),
        x,
        lambda: lam,
        z_lower: zl,
        z_upper: zu,
        objective: obj,
        iterations: ctx.iterations,
        time,
        eval_time: ctx.eval_time,
    })
}

/// One stage of [`solve_mpcc_ipopt`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct IpoptStage {
    pub eps: f64,
    pub status: IpoptStatus,
    pub iterations: usize,
    pub time: f64,
    /// Objective of the original problem at the stage's point.
    pub objective: f64,
    /// max |min(G_i, H_i)| over the complementarity pairs.
    pub complementarity: f64,
}

/// IPOPT on an MPCC through one of our reformulations and an eps schedule.
#[derive(Clone, Debug)]
pub struct IpoptMpccResult {
    /// The last stage's status.
    pub status: IpoptStatus,
    /// The original variables (no reformulation slacks).
    pub x: Vec<f64>,
    pub objective: f64,
    pub complementarity: f64,
    pub iterations: usize,
    pub time: f64,
    pub eval_time: f64,
    pub stages: Vec<IpoptStage>,
}

/// Solves the MPCC of `builder` with IPOPT: the program reformulated by `form`, one IPOPT
/// solve per eps of `schedule` (the relaxation `G_i H_i <= eps`), each after the first
/// warm-started from the last one's primal and dual point with `mu_init = 1e-4`. A failed
/// stage ends the schedule; the point returned is then the one IPOPT ended that stage at
/// (what its status describes), not the last converged stage's.
pub fn solve_mpcc_ipopt(
    builder: &crate::ProgramBuilder,
    form: crate::Reformulation,
    schedule: &[f64],
    settings: &IpoptSettings,
) -> Result<IpoptMpccResult, IpoptError> {
    let t0 = Instant::now();
    let n0 = builder.num_vars();
    let mut prog = builder.build(form);
    let mut x = vec![0.0; prog.n()];
    prog.initial_point(&mut x);
    let mut duals: Option<(Vec<f64>, Vec<f64>, Vec<f64>)> = None;
    let (mut stages, mut status) = (Vec::new(), IpoptStatus::SolveSucceeded);
    let (mut iterations, mut eval_time) = (0, 0.0);
    for &eps in schedule {
        prog.set_eps(eps);
        let mut st = settings.clone();
        if duals.is_some() {
            st.warm_start = true;
            st.mu_init = 1e-4;
        }
        st.max_cpu_time = (settings.max_cpu_time - t0.elapsed().as_secs_f64()).max(1e-3);
        let d = duals.as_ref().map(|(l, a, b)| (&l[..], &a[..], &b[..]));
        let r = solve_ipopt(&prog, Some(&x), d, &st)?;
        iterations += r.iterations;
        eval_time += r.eval_time;
        status = r.status;
        stages.push(IpoptStage {
            eps,
            status: r.status,
            iterations: r.iterations,
            time: r.time,
            objective: crate::mpcc::original_objective(builder, &r.x[..n0]),
            complementarity: crate::mpcc::pair_residual(builder, &r.x[..n0]),
        });
        if r.x.iter().all(|v| v.is_finite()) {
            x = r.x;
            duals = Some((r.lambda, r.z_lower, r.z_upper));
        }
        if !r.status.converged() {
            break;
        }
    }
    x.truncate(n0);
    Ok(IpoptMpccResult {
        status,
        objective: crate::mpcc::original_objective(builder, &x),
        complementarity: crate::mpcc::pair_residual(builder, &x),
        x,
        iterations,
        time: t0.elapsed().as_secs_f64(),
        eval_time,
        stages,
    })
}
