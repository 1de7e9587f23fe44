//! The projected-Newton box QP and the box limits inside the solver.

use nalgebra::{SMatrix, SVector};
use plato_ilqg::{BoxQpConfig, Ilqg, IlqgConfig, Problem, QuadraticCost, box_qp};
use proptest::prelude::*;

use crate::strategies::{lq_problem, matrix, spd, vector};
use crate::systems::LinearSystem;

const K: usize = 4;

fn objective(h: &SMatrix<f64, K, K>, g: &SVector<f64, K>, x: &SVector<f64, K>) -> f64 {
    0.5 * x.dot(&(h * x)) + g.dot(x)
}

/// Exact minimum by enumerating all 3^K active sets (free, at lower, at
/// upper) and keeping the best feasible stationary point.
fn brute_force(
    h: &SMatrix<f64, K, K>,
    g: &SVector<f64, K>,
    lo: &SVector<f64, K>,
    hi: &SVector<f64, K>,
) -> f64 {
    let mut best = f64::INFINITY;
    for code in 0..3usize.pow(K as u32) {
        let mut state = [0usize; K];
        let mut c = code;
        for s in state.iter_mut() {
            *s = c % 3;
            c /= 3;
        }
        let mut x = SVector::<f64, K>::zeros();
        let free: Vec<usize> = (0..K).filter(|&i| state[i] == 0).collect();
        for i in 0..K {
            match state[i] {
                1 => x[i] = lo[i],
                2 => x[i] = hi[i],
                _ => {}
            }
        }
        if !free.is_empty() {
            let n = free.len();
            let mut hff = nalgebra::DMatrix::<f64>::zeros(n, n);
            let mut rhs = nalgebra::DVector::<f64>::zeros(n);
            for (a, &i) in free.iter().enumerate() {
                let mut r = -g[i];
                for j in 0..K {
                    if state[j] != 0 {
                        r -= h[(i, j)] * x[j];
                    }
                }
                rhs[a] = r;
                for (b, &j) in free.iter().enumerate() {
                    hff[(a, b)] = h[(i, j)];
                }
            }
            let sol = hff.lu().solve(&rhs).unwrap();
            for (a, &i) in free.iter().enumerate() {
                x[i] = sol[a];
            }
        }
        if (0..K).all(|i| x[i] >= lo[i] - 1e-12 && x[i] <= hi[i] + 1e-12) {
            best = best.min(objective(h, g, &x));
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn box_qp_finds_the_constrained_minimum(
        h in spd::<K>(1.0, 0.05),
        g in vector::<K>(3.0),
        centre in vector::<K>(1.0),
        width in vector::<K>(1.0),
        x0 in vector::<K>(2.0),
    ) {
        let lo = centre - width.abs() - SVector::repeat(0.01);
        let hi = centre + width.abs() + SVector::repeat(0.01);
        let cfg = BoxQpConfig { max_iterations: 50, gradient_tolerance: 1e-12 };
        let sol = box_qp(&h, &g, &lo, &hi, &x0, &cfg).unwrap();
        let x = sol.x;
        prop_assert!((0..K).all(|i| x[i] >= lo[i] && x[i] <= hi[i]));
        let grad = g + h * x;
        for i in 0..K {
            if sol.free[i] {
                prop_assert!(grad[i].abs() < 1e-7 * (1.0 + g.amax()), "free gradient {}", grad[i]);
            } else {
                prop_assert!((x[i] == lo[i] && grad[i] > 0.0) || (x[i] == hi[i] && grad[i] < 0.0));
            }
        }
        let best = brute_force(&h, &g, &lo, &hi);
        prop_assert!(objective(&h, &g, &x) <= best + 1e-9 * (1.0 + best.abs()),
            "box QP {} vs brute force {}", objective(&h, &g, &x), best);
    }

    /// The gains on the free subspace are the derivative of the constrained
    /// minimiser with respect to a linear change of the gradient, and zero on
    /// clamped dimensions.
    #[test]
    fn free_subspace_gains_are_the_sensitivity(
        h in spd::<K>(1.0, 0.2),
        g in vector::<K>(3.0),
        qux in matrix::<K, 3>(1.0),
        half_width in 0.05f64..1.0,
    ) {
        let lo = SVector::<f64, K>::repeat(-half_width);
        let hi = SVector::<f64, K>::repeat(half_width);
        let cfg = BoxQpConfig { max_iterations: 50, gradient_tolerance: 1e-13 };
        let base = box_qp(&h, &g, &lo, &hi, &SVector::zeros(), &cfg).unwrap();
        // Skip degenerate points where the active set changes under tiny moves.
        let grad = g + h * base.x;
        for i in 0..K {
            prop_assume!(base.free[i] || grad[i].abs() > 1e-3);
            prop_assume!(!base.free[i] || (base.x[i] - lo[i]).min(hi[i] - base.x[i]) > 1e-3);
        }
        let mut rhs = qux;
        for i in 0..K {
            if !base.free[i] {
                rhs.row_mut(i).fill(0.0);
            }
        }
        let gain = -base.factor.solve(&rhs);
        let eps = 1e-6;
        for j in 0..3 {
            let gp = g + qux.column(j) * eps;
            let moved = box_qp(&h, &gp, &lo, &hi, &base.x, &cfg).unwrap();
            let fd = (moved.x - base.x) / eps;
            prop_assert!((fd - gain.column(j)).amax() < 1e-5 * (1.0 + gain.amax()),
                "column {}: {} vs {}", j, fd, gain.column(j));
        }
        for i in 0..K {
            if !base.free[i] {
                prop_assert!(gain.row(i).iter().all(|v| *v == 0.0));
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Tight control limits on random LQ problems: controls stay in the box,
    /// clamped controls get no feedback, and the result is no worse than the
    /// clamped unconstrained LQR plan.
    #[test]
    fn solver_controls_stay_in_the_box(
        (sys, q, r, qf, xr, ur, x0) in lq_problem::<4, 2>(),
        limit in 0.05f64..0.5,
    ) {
        let sys = LinearSystem { lower: SVector::repeat(-limit), upper: SVector::repeat(limit), ..sys };
        let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
        let mut solver = Ilqg::<4, 4, 2>::new(15, IlqgConfig::default()).unwrap();
        let sol = solver.solve(Problem::without_prior(&sys, &cost), &x0, None).unwrap();
        prop_assert!(sol.stats.cost <= sol.stats.initial_cost);
        prop_assert!(sol.stats.converged, "{:?}", sol.stats);
        for t in 0..15 {
            for i in 0..2 {
                let u = sol.controls[t][i];
                prop_assert!((-limit..=limit).contains(&u), "u[{}][{}] = {}", t, i, u);
                if sol.clamped[t][i] {
                    prop_assert!(sol.gains[t].row(i).iter().all(|v| *v == 0.0));
                    // Clamped in the last backward pass: at convergence the
                    // control sits on its bound.
                    prop_assert!(limit - u.abs() < 1e-6, "u[{}][{}] = {} {:?}", t, i, u, sol.stats);
                }
            }
        }
        // Any perturbation of the plan inside the box costs at least as much
        // (local optimality), checked along random feasible directions.
        let base = sol.stats.cost;
        let controls = sol.controls.clone();
        let eval = |us: &[SVector<f64, 2>]| {
            use plato_ilqg::Cost;
            let mut x = x0;
            let mut c = 0.0;
            for (t, u) in us.iter().enumerate() {
                c += cost.stage_cost(t, &x, u);
                x = plato_dynamics::Dynamics::step(&sys, &x, u);
            }
            c + cost.terminal_cost(&x)
        };
        prop_assert!((eval(&controls) - base).abs() < 1e-9 * (1.0 + base.abs()));
        for k in 0..8 {
            let mut us = controls.clone();
            for (t, u) in us.iter_mut().enumerate() {
                let d = 1e-3 * (((t * 7 + k * 13) % 11) as f64 - 5.0) / 5.0;
                *u = (*u + SVector::repeat(d)).sup(&sys.lower).inf(&sys.upper);
            }
            prop_assert!(eval(&us) >= base - 1e-7 * (1.0 + base.abs()));
        }
    }
}

/// Regression (proptest case `acae726c…` in `proptest-regressions/boxqp.txt`
/// of `solver_controls_stay_in_the_box`): on this open-loop unstable system
/// with tight limits, 29 of the 30 optimal controls sit on a bound. The
/// feedback of a control just inside its bound (3e-5 away, gain 1.6) was
/// clamped in every line-search trial down to the smallest step, so the
/// local model credited corrections the box forbids; the solver answered
/// with more regularisation, and stopped at 100 iterations (regularisation
/// 100, 46 line-search failures, gradient 0.124, cost 452.5 against the
/// optimum 381.578). Such a control is now pinned at the bound it hit.
#[test]
fn feedback_clamped_at_a_bound_stalled_the_line_search() {
    // nalgebra's Debug layout: one inner array per column.
    let columns = |c: [[f64; 4]; 4]| SMatrix::<f64, 4, 4>::from_fn(|r, k| c[k][r]);
    let a = columns([
        [
            1.2916362180539376,
            -0.2275522541601544,
            -0.18027640184017701,
            -0.12662742570680538,
        ],
        [
            -0.2923025465269738,
            1.272608321611358,
            0.0772647998505672,
            -0.14743403541342182,
        ],
        [
            0.1344708034182051,
            0.1702458768938026,
            1.2766408092549204,
            -0.09077501510429646,
        ],
        [
            0.19440201628845183,
            -0.16353133028952824,
            0.0,
            0.8582233006102209,
        ],
    ]);
    let b = SMatrix::<f64, 4, 2>::from_column_slice(&[
        0.7497387297682059,
        -0.39723910357994147,
        -0.13601651474425971,
        -0.10529921066610781,
        0.3397260661366811,
        -0.9304549481170913,
        -0.6282127270309276,
        0.0,
    ]);
    let c = SVector::<f64, 4>::new(
        -0.012317275137294756,
        -0.032071574931135355,
        -0.07769184640634495,
        -0.04964486649949113,
    );
    let q = columns([
        [
            1.4896481809420388,
            0.30590969477886476,
            0.5363564133972823,
            -0.8667598502164934,
        ],
        [
            0.30590969477886476,
            2.158354668551968,
            0.6929880210947837,
            -1.244828411542787,
        ],
        [
            0.5363564133972823,
            0.6929880210947837,
            1.2145430005558615,
            -0.21495213101382338,
        ],
        [
            -0.8667598502164934,
            -1.244828411542787,
            -0.21495213101382338,
            2.1897965625968134,
        ],
    ]);
    let r = SMatrix::<f64, 2, 2>::new(0.6574450972327928, 0.0, 0.0, 0.14399310788273217);
    let qf = columns([
        [
            4.964197705333158,
            -0.4539473825642546,
            -1.257916922200555,
            0.0,
        ],
        [
            -0.4539473825642546,
            1.0618693612662953,
            0.197022278755925,
            0.0,
        ],
        [
            -1.257916922200555,
            0.197022278755925,
            3.74935804332372,
            0.18296668781929323,
        ],
        [0.0, 0.0, 0.18296668781929323, 1.1879346703371483],
    ]);
    let xr = SVector::<f64, 4>::new(
        -0.10986204944047617,
        0.2270337687493479,
        0.6245335027144177,
        -0.814505277561805,
    );
    let ur = SVector::<f64, 2>::new(0.0, 0.6909752715565582);
    let x0 = SVector::<f64, 4>::new(
        0.779169530320074,
        -0.20148882782573044,
        0.0,
        -1.7864454895401047,
    );
    let limit = 0.37685539802210377;
    let sys = LinearSystem {
        lower: SVector::repeat(-limit),
        upper: SVector::repeat(limit),
        ..LinearSystem::unbounded(a, b, c)
    };
    let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
    let mut solver = Ilqg::<4, 4, 2>::new(15, IlqgConfig::default()).unwrap();
    let stats = solver
        .solve(Problem::without_prior(&sys, &cost), &x0, None)
        .unwrap()
        .stats;
    assert!(stats.converged, "{stats:?}");
    assert!(
        stats.iterations <= 70 && stats.line_search_failures <= 10,
        "{stats:?}"
    );
    // The optimum, also reached (after 145 iterations) before the fix with a
    // budget of 1000.
    assert!((stats.cost - 381.578397369170).abs() < 1e-6, "{stats:?}");
    assert_eq!(stats.clamped, 29, "{stats:?}");
}
