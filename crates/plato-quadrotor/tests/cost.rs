//! The task cost's expansion against finite differences, at random states
//! in a forest.

use nalgebra::{SMatrix, SVector, Vector3};
use plato_dynamics::{Dynamics, Quadrotor, quadrotor};
use plato_ilqg::{Cost, StageExpansion, TerminalExpansion};
use plato_quadrotor::{CeilingConfig, TaskCost, TaskCostConfig, VEHICLE_RADIUS};
use plato_world::prelude::*;
use plato_world::{ForestConfig, Obstacle, Scene, World};
use proptest::prelude::*;

use crate::strategies::{flight_state, forest_seed, motor_speeds};

type State = SVector<f64, 13>;
type Tangent = SVector<f64, 12>;

fn forest(seed: u64, x: f64) -> World {
    let mut f = World::new(ForestConfig {
        seed,
        ..ForestConfig::default()
    })
    .unwrap();
    f.advance(&Vector3::new(x, 0.0, 1.0));
    f
}

/// `φ(dx) = l(x ⊕ dx, u)`.
fn phi(cost: &TaskCost<'_>, quad: &Quadrotor, x: &State, u: &SVector<f64, 4>, dx: &Tangent) -> f64 {
    cost.stage_cost(0, &quad.integrate(x, dx), u)
}

fn unit(i: usize) -> Tangent {
    let mut e = Tangent::zeros();
    e[i] = 1.0;
    e
}

/// Central-difference gradient of φ at 0 with step `h`.
fn fd_gradient(
    cost: &TaskCost<'_>,
    quad: &Quadrotor,
    x: &State,
    u: &SVector<f64, 4>,
    h: f64,
) -> Tangent {
    Tangent::from_fn(|i, _| {
        let e = unit(i) * h;
        (phi(cost, quad, x, u, &e) - phi(cost, quad, x, u, &(-e))) / (2.0 * h)
    })
}

/// Central second differences of φ at 0.
fn fd_hessian(
    cost: &TaskCost<'_>,
    quad: &Quadrotor,
    x: &State,
    u: &SVector<f64, 4>,
    h: f64,
) -> SMatrix<f64, 12, 12> {
    let mut hess = SMatrix::<f64, 12, 12>::zeros();
    for i in 0..12 {
        for j in i..12 {
            let (a, b) = (unit(i) * h, unit(j) * h);
            let v = (phi(cost, quad, x, u, &(a + b))
                - phi(cost, quad, x, u, &(a - b))
                - phi(cost, quad, x, u, &(b - a))
                + phi(cost, quad, x, u, &(-a - b)))
                / (4.0 * h * h);
            hess[(i, j)] = v;
            hess[(j, i)] = v;
        }
    }
    hess
}

/// Whether the nearest-obstacle structure is smooth around `p`: the
/// gradient of the signed distance is the same at `p ± 2 mm` along each
/// axis (no switch of the nearest obstacle, not at the ground crossover).
fn distance_is_smooth(scene: &dyn Scene, p: &Vector3<f64>) -> bool {
    let g0 = scene.signed_distance(p, VEHICLE_RADIUS).gradient;
    (0..3).all(|k| {
        let mut d = Vector3::zeros();
        d[k] = 2e-3;
        let gp = scene.signed_distance(&(p + d), VEHICLE_RADIUS).gradient;
        let gm = scene.signed_distance(&(p - d), VEHICLE_RADIUS).gradient;
        (gp - g0).norm() < 0.05 && (gm - g0).norm() < 0.05
    })
}

/// A hinge argument `s` at least 3 mm from the kinks of the smoothed hinge
/// of width `delta` (0 and `delta`), so second differences do not straddle
/// a kink of φ''.
fn away_from_kinks(s: f64, delta: f64) -> bool {
    let margin = 3e-3;
    s.abs() > margin && (s - delta).abs() > margin
}

/// The obstacle hinge's argument `s = d_safe − sd(p)` is away from its kinks.
fn hinge_zone_is_stable(scene: &dyn Scene, p: &Vector3<f64>, c: &TaskCostConfig) -> bool {
    let s = c.d_safe_m - scene.signed_distance(p, c.vehicle_radius_m).distance;
    away_from_kinks(s, c.hinge_width_m)
}

fn check_expansion(seed: u64, x: State, u: SVector<f64, 4>) -> Result<(), TestCaseError> {
    check_expansion_with(TaskCostConfig::default(), seed, x, u)
}

/// Whether the ceiling's hinge (if any) is active at height `z`, and its
/// argument is away from its kinks.
fn ceiling_state(c: &TaskCostConfig, z: f64) -> (bool, bool) {
    c.ceiling.map_or((false, true), |ceiling| {
        let s = z - ceiling.height_m;
        (s > 0.0, away_from_kinks(s, c.hinge_width_m))
    })
}

fn check_expansion_with(
    config: TaskCostConfig,
    seed: u64,
    x: State,
    u: SVector<f64, 4>,
) -> Result<(), TestCaseError> {
    let quad = Quadrotor::hummingbird();
    let p = quadrotor::position(&x);
    let scene = forest(seed, p.x);
    let (ceiling_active, ceiling_stable) = ceiling_state(&config, p.z);
    prop_assume!(ceiling_stable);
    let cost = TaskCost::new(&scene, config, quad.hover_control())
        .unwrap()
        .with_target_velocity(Vector3::new(2.0, 0.3, 0.0));
    prop_assume!(distance_is_smooth(&scene, &p));
    prop_assume!(hinge_zone_is_stable(&scene, &p, &config));

    let mut exp = StageExpansion::<12, 4>::zeros();
    let value = cost.stage_expansion(0, &x, &u, &mut exp);
    prop_assert!((value - cost.stage_cost(0, &x, &u)).abs() <= 1e-9 * value.abs().max(1.0));

    // Gradient in the state tangent: exact.
    let g = fd_gradient(&cost, &quad, &x, &u, 1e-6);
    let scale = exp.lx.amax().max(1.0);
    for i in 0..12 {
        prop_assert!(
            (g[i] - exp.lx[i]).abs() <= 2e-5 * scale,
            "lx[{i}] = {} vs finite differences {}",
            exp.lx[i],
            g[i]
        );
    }
    // Control gradient and Hessian: exact (quadratic term).
    for k in 0..4 {
        let h = 1e-3;
        let mut du = SVector::<f64, 4>::zeros();
        du[k] = h;
        let fd =
            (cost.stage_cost(0, &x, &(u + du)) - cost.stage_cost(0, &x, &(u - du))) / (2.0 * h);
        prop_assert!((fd - exp.lu[k]).abs() <= 1e-6 * exp.lu.amax().max(1.0));
        let fd2 = (cost.stage_cost(0, &x, &(u + du)) - 2.0 * cost.stage_cost(0, &x, &u)
            + cost.stage_cost(0, &x, &(u - du)))
            / (h * h);
        prop_assert!(
            (fd2 - exp.luu[(k, k)]).abs() <= 1e-3,
            "luu {fd2} vs {}",
            exp.luu[(k, k)]
        );
    }
    prop_assert_eq!(exp.lux, SMatrix::<f64, 4, 12>::zeros());

    // State Hessian.
    let hess = fd_hessian(&cost, &quad, &x, &u, 1e-4);
    let lxx = exp.lxx;
    prop_assert!((lxx - lxx.transpose()).amax() <= 1e-9 * lxx.amax());
    let min_eig = lxx.symmetric_eigenvalues().min();
    prop_assert!(min_eig >= -1e-9 * lxx.amax(), "lxx not PSD: {min_eig}");
    // Exact blocks: velocity and angular velocity (and all cross terms of them).
    for i in 6..12 {
        for j in 0..12 {
            prop_assert!(
                (hess[(i, j)] - lxx[(i, j)]).abs() <= 1e-2 + 1e-6 * lxx.amax(),
                "lxx[{i},{j}] = {} vs finite differences {}",
                lxx[(i, j)],
                hess[(i, j)]
            );
        }
    }
    // Rotation block: Gauss-Newton, off by O(|e|) terms only.
    let e = quad
        .difference(&quadrotor::state_at_rest(&p), &x)
        .fixed_rows::<3>(3)
        .norm();
    let rot_fd = hess.fixed_view::<3, 3>(3, 3).into_owned();
    let rot = lxx.fixed_view::<3, 3>(3, 3).into_owned();
    let bound = 2.0 * config.orientation_weight * (1.5 * e + 0.5 * e * e) + 1e-2;
    prop_assert!(
        (rot_fd - rot).norm() <= bound,
        "rotation block off by {} > {bound} at |e| = {e}",
        (rot_fd - rot).norm()
    );
    // Position block: the Gauss-Newton model over-estimates the exact
    // curvature by a PSD amount (the dropped −w_o φ' ∇²sd is NSD for
    // convex obstacles, and the linear zone adds a positive c g gᵀ).
    let sd = scene.signed_distance(&p, VEHICLE_RADIUS).distance;
    if sd > 0.01 {
        let pos_fd = hess.fixed_view::<3, 3>(0, 0).into_owned();
        let pos = lxx.fixed_view::<3, 3>(0, 0).into_owned();
        let diff = pos - pos_fd;
        let tol = 1e-3 * pos.amax().max(1e3);
        prop_assert!(
            diff.symmetric_eigenvalues().min() >= -tol,
            "position block: GN − exact has eigenvalue {} (tol {tol})",
            diff.symmetric_eigenvalues().min()
        );
        // ... and equals it exactly where the hinge is inactive.
        let s = config.d_safe_m - sd;
        if s < 0.0 && !ceiling_active {
            prop_assert!(diff.amax() <= tol, "inactive hinge, diff {}", diff.amax());
        }
    }
    // No cross terms between position, rotation and the rest.
    for i in 0..6 {
        for j in 6..12 {
            prop_assert!(hess[(i, j)].abs() <= 1e-2 && lxx[(i, j)] == 0.0);
        }
    }
    for i in 0..3 {
        for j in 3..6 {
            prop_assert!(hess[(i, j)].abs() <= 1e-2 && lxx[(i, j)] == 0.0);
        }
    }
    Ok(())
}

/// A position at clearance `clearance` (m, sphere surface to bark) from a
/// tree near `x`, in direction `angle` around it, at height `z`.
fn near_tree(scene: &World, x: f64, angle: f64, clearance: f64, z: f64) -> Option<Vector3<f64>> {
    let trees = scene.obstacles_in(x - 3.0, x + 3.0);
    let tree = trees.iter().find_map(|o| match o {
        Obstacle::Cylinder(c) => Some(*c),
        _ => None,
    })?;
    let r = tree.radius + VEHICLE_RADIUS + clearance;
    Some(Vector3::new(
        tree.x + r * angle.cos(),
        tree.y + r * angle.sin(),
        z,
    ))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn expansion_matches_finite_differences_in_a_forest(
        seed in forest_seed(),
        x in flight_state(),
        u in motor_speeds(),
    ) {
        check_expansion(seed, x, u)?;
    }

    #[test]
    fn expansion_matches_finite_differences_near_trees(
        seed in forest_seed(),
        x in flight_state(),
        u in motor_speeds(),
        angle in 0.0f64..std::f64::consts::TAU,
        clearance in 0.0f64..0.7,
    ) {
        let scene = forest(seed, x[0]);
        let Some(p) = near_tree(&scene, x[0], angle, clearance, x[2]) else {
            return Err(TestCaseError::reject("no tree nearby"));
        };
        let mut y = x;
        y.fixed_rows_mut::<3>(0).copy_from(&p);
        check_expansion(seed, y, u)?;
    }

    #[test]
    fn expansion_matches_finite_differences_under_a_ceiling(
        seed in forest_seed(),
        x in flight_state(),
        u in motor_speeds(),
        z in 2.5f64..4.5,
        weight in 1e3f64..1e5,
    ) {
        let config = TaskCostConfig {
            ceiling: Some(CeilingConfig { weight, height_m: 3.0 }),
            ..TaskCostConfig::default()
        };
        let mut y = x;
        y[2] = z;
        check_expansion_with(config, seed, y, u)?;
    }

    #[test]
    fn terminal_expansion_is_the_scaled_state_part(
        seed in forest_seed(),
        x in flight_state(),
        w in 0.0f64..10.0,
    ) {
        let quad = Quadrotor::hummingbird();
        let scene = forest(seed, x[0]);
        let hover = quad.hover_control();
        let config = TaskCostConfig { terminal_weight: w, ..TaskCostConfig::default() };
        let cost = TaskCost::new(&scene, config, hover).unwrap();
        let mut st = StageExpansion::<12, 4>::zeros();
        let stage = cost.stage_expansion(0, &x, &hover, &mut st);
        let mut te = TerminalExpansion::<12>::zeros();
        let term = cost.terminal_expansion(&x, &mut te);
        prop_assert!((term - w * stage).abs() <= 1e-9 * stage.abs().max(1.0));
        prop_assert!((te.lx - st.lx * w).amax() <= 1e-9 * st.lx.amax().max(1.0));
        prop_assert!((te.lxx - st.lxx * w).amax() <= 1e-9 * st.lxx.amax().max(1.0));
        prop_assert!((cost.terminal_cost(&x) - term).abs() <= 1e-9 * term.abs().max(1.0));
    }
}

#[test]
fn cost_is_zero_at_the_target_far_from_obstacles() {
    let quad = Quadrotor::hummingbird();
    let scene = forest(3, 0.0);
    let cfg = TaskCostConfig::default();
    let cost = TaskCost::new(&scene, cfg, quad.hover_control()).unwrap();
    // The forest has no trees before x = 5 m.
    let x = quadrotor::state_from_parts(
        &Vector3::new(1.0, 0.0, cfg.target_height_m),
        &nalgebra::UnitQuaternion::identity(),
        &Vector3::new(cfg.target_speed_m_s, 0.0, 0.0),
        &Vector3::zeros(),
    );
    assert_eq!(cost.stage_cost(0, &x, &quad.hover_control()), 0.0);
}

#[test]
fn hinge_penalises_only_within_d_safe() {
    let quad = Quadrotor::hummingbird();
    let scene = forest(5, 20.0);
    let cfg = TaskCostConfig::default();
    let cost = TaskCost::new(&scene, cfg, quad.hover_control()).unwrap();
    let far = near_tree(&scene, 20.0, 0.3, cfg.d_safe_m + 0.05, 1.2).unwrap();
    let sd = scene.signed_distance(&far, VEHICLE_RADIUS).distance;
    if sd > cfg.d_safe_m {
        assert_eq!(cost.obstacle_cost(&far), 0.0);
    }
    let close = near_tree(&scene, 20.0, 0.3, 0.1, 1.2).unwrap();
    let sd = scene.signed_distance(&close, VEHICLE_RADIUS).distance;
    assert!(sd <= 0.1 + 1e-9);
    let s = cfg.d_safe_m - sd;
    let expected = cfg.obstacle_weight * (s - 0.5 * cfg.hinge_width_m);
    assert!((cost.obstacle_cost(&close) - expected).abs() <= 1e-6 * expected);
}

#[test]
fn ceiling_penalises_only_above_its_height() {
    let quad = Quadrotor::hummingbird();
    let scene = forest(3, 0.0);
    let ceiling = CeilingConfig {
        weight: 2e4,
        height_m: 3.0,
    };
    let cfg = TaskCostConfig {
        ceiling: Some(ceiling),
        ..TaskCostConfig::default()
    };
    let with = TaskCost::new(&scene, cfg, quad.hover_control()).unwrap();
    let without = TaskCost::new(&scene, TaskCostConfig::default(), quad.hover_control()).unwrap();
    let u = quad.hover_control();
    let at = |z: f64| quadrotor::state_at_rest(&Vector3::new(0.0, 0.0, z));
    for z in [1.2, 2.0, 2.999] {
        assert_eq!(
            with.stage_cost(0, &at(z), &u),
            without.stage_cost(0, &at(z), &u)
        );
    }
    // In the linear zone: w_c (s - δ/2) on top of the cost without it.
    let s = 0.5;
    let extra = with.stage_cost(0, &at(3.0 + s), &u) - without.stage_cost(0, &at(3.0 + s), &u);
    let expected = ceiling.weight * (s - 0.5 * cfg.hinge_width_m);
    assert!(
        (extra - expected).abs() <= 1e-9 * expected,
        "{extra} vs {expected}"
    );
}

#[test]
fn ceiling_fields_are_checked_by_name() {
    for (ceiling, field) in [
        (
            CeilingConfig {
                weight: 0.0,
                height_m: 3.0,
            },
            "ceiling.weight",
        ),
        (
            CeilingConfig {
                weight: 1.0,
                height_m: f64::NAN,
            },
            "ceiling.height_m",
        ),
    ] {
        let cfg = TaskCostConfig {
            ceiling: Some(ceiling),
            ..TaskCostConfig::default()
        };
        let err = cfg.validate().unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
}

#[test]
fn non_finite_states_never_give_nan() {
    let quad = Quadrotor::hummingbird();
    let scene = forest(1, 0.0);
    let cost = TaskCost::new(&scene, TaskCostConfig::default(), quad.hover_control()).unwrap();
    let mut x = quadrotor::state_at_rest(&Vector3::new(1.0, 0.0, 1.0));
    x[7] = f64::NAN;
    let c = cost.stage_cost(0, &x, &quad.hover_control());
    assert!(!c.is_nan());
    let mut exp = StageExpansion::<12, 4>::zeros();
    let c = cost.stage_expansion(0, &x, &quad.hover_control(), &mut exp);
    assert!(!c.is_nan());
    assert!(exp.lx.iter().chain(exp.lxx.iter()).all(|v| v.is_finite()));
    let mut te = TerminalExpansion::<12>::zeros();
    assert!(!cost.terminal_expansion(&x, &mut te).is_nan());
}

#[test]
fn target_velocity_follows_the_canyon_and_centres() {
    let mut canyon = plato_world::World::new(plato_world::CanyonConfig {
        seed: 4,
        ..Default::default()
    })
    .unwrap();
    canyon.advance(&Vector3::new(30.0, 0.0, 1.0));
    let cfg = TaskCostConfig::canyon();
    let tp = canyon.track_point(30.0);
    let on_line = cfg.target_velocity(&canyon, &Vector3::new(30.0, tp.y, 1.2));
    assert!((on_line.norm() - 6.0).abs() < 1e-9);
    assert!((on_line.y.atan2(on_line.x) - tp.heading).abs() < 1e-9);
    // Off the centre line to the left: the centring term points right.
    let left = cfg.target_velocity(&canyon, &Vector3::new(30.0, tp.y + 1.0, 1.2));
    let normal = Vector3::new(-tp.heading.sin(), tp.heading.cos(), 0.0);
    assert!(left.dot(&normal) < 0.0);
    // The forest task is +x at 2 m/s.
    let f = forest(0, 0.0);
    let v = TaskCostConfig::forest().target_velocity(&f, &Vector3::new(10.0, 3.0, 1.0));
    assert_eq!(v, Vector3::new(2.0, 0.0, 0.0));
}
