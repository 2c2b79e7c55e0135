//! The quadratic programs of `mpc` and `zvd-mpc`, solved by Clarabel (a maintained, pure-Rust
//! interior-point solver for convex cone programs, the successor of ECOS; OSQP's Rust crate
//! builds its C library).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};

/// `min ½·wᵀH·w + fᵀw  s.t.  A·w ≤ b` by Clarabel within `max_iter` interior-point iterations,
/// `H` dense and symmetric (its upper triangle is read), `A` by rows: the iterations taken and
/// the solution if solved (`None` before either when the solver refuses the problem). The
/// programs of `mpc` and `zvd-mpc`.
pub(crate) fn solve_qp(
    h: &[Vec<f64>],
    f: &[f64],
    rows: &[Vec<f64>],
    rhs: &[f64],
    max_iter: u32,
) -> Option<(u32, Option<Vec<f64>>)> {
    let n = h.len();
    let upper: Vec<Vec<f64>> =
        (0..n).map(|s| (0..n).map(|t| if t >= s { h[s][t] } else { 0.0 }).collect()).collect();
    let settings =
        DefaultSettings { verbose: false, max_iter, presolve_enable: false, ..DefaultSettings::default() };
    let cones = [NonnegativeConeT(rows.len())];
    let mut solver =
        DefaultSolver::new(&CscMatrix::from(&upper), f, &CscMatrix::from(rows), rhs, &cones, settings)
            .ok()?;
    solver.solve();
    let solved = matches!(solver.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved);
    Some((solver.solution.iterations, solved.then(|| solver.solution.x.clone())))
}
