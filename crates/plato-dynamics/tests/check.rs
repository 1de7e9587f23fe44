//! The derivative checker itself.

use nalgebra::{Matrix2, SMatrix, Vector1, Vector2};
use plato_dynamics::check::{
    DEFAULT_ABS_FLOOR, DEFAULT_EPS, check_jacobians, finite_difference_jacobians,
    max_relative_error,
};
use plato_dynamics::{Dynamics, DynamicsError, Pendulum, PendulumParams};

/// `x₊ = A x + B u + c u²` with controls in [0, 1]: a quartic-exact stencil
/// must recover the Jacobians to rounding, at the bounds too.
struct Quadratic;

const A: Matrix2<f64> = Matrix2::new(1.0, 0.1, -0.3, 0.9);

impl Dynamics<2, 2, 1> for Quadratic {
    fn dt(&self) -> f64 {
        0.1
    }
    fn step(&self, x: &Vector2<f64>, u: &Vector1<f64>) -> Vector2<f64> {
        let u = self.clamp_control(u)[0];
        A * x + Vector2::new(0.5 * u, 2.0 * u * u)
    }
    fn step_with_jacobians(
        &self,
        x: &Vector2<f64>,
        u: &Vector1<f64>,
        fx: &mut Matrix2<f64>,
        fu: &mut SMatrix<f64, 2, 1>,
    ) -> Vector2<f64> {
        let uc = self.clamp_control(u)[0];
        *fx = A;
        *fu = SMatrix::<f64, 2, 1>::new(0.5, 4.0 * uc);
        self.step(x, u)
    }
    fn integrate(&self, x: &Vector2<f64>, dx: &Vector2<f64>) -> Vector2<f64> {
        x + dx
    }
    fn difference(&self, x0: &Vector2<f64>, x1: &Vector2<f64>) -> Vector2<f64> {
        x1 - x0
    }
    fn control_lower(&self) -> Vector1<f64> {
        Vector1::new(0.0)
    }
    fn control_upper(&self) -> Vector1<f64> {
        Vector1::new(1.0)
    }
    fn nominal_control(&self) -> Vector1<f64> {
        Vector1::new(0.5)
    }
}

#[test]
fn exact_on_a_quadratic_model_inside_and_at_the_bounds() {
    for u in [0.0, 1e-4, 0.5, 1.0 - 1e-4, 1.0] {
        let (fx, fu) = finite_difference_jacobians(
            &Quadratic,
            &Vector2::new(0.3, -2.0),
            &Vector1::new(u),
            DEFAULT_EPS,
        )
        .unwrap();
        assert!((fx - A).amax() < 1e-12, "{fx}");
        assert!(
            (fu[0] - 0.5).abs() < 1e-12 && (fu[1] - 4.0 * u).abs() < 1e-11,
            "u = {u}: {fu}"
        );
    }
}

/// A model whose analytic Jacobian is wrong in one entry.
struct Broken(Pendulum);

impl Dynamics<2, 2, 1> for Broken {
    fn dt(&self) -> f64 {
        self.0.dt()
    }
    fn step(&self, x: &Vector2<f64>, u: &Vector1<f64>) -> Vector2<f64> {
        self.0.step(x, u)
    }
    fn step_with_jacobians(
        &self,
        x: &Vector2<f64>,
        u: &Vector1<f64>,
        fx: &mut Matrix2<f64>,
        fu: &mut SMatrix<f64, 2, 1>,
    ) -> Vector2<f64> {
        let y = self.0.step_with_jacobians(x, u, fx, fu);
        fx[(1, 0)] *= 1.0 + 1e-4;
        y
    }
    fn integrate(&self, x: &Vector2<f64>, dx: &Vector2<f64>) -> Vector2<f64> {
        self.0.integrate(x, dx)
    }
    fn difference(&self, x0: &Vector2<f64>, x1: &Vector2<f64>) -> Vector2<f64> {
        self.0.difference(x0, x1)
    }
    fn control_lower(&self) -> Vector1<f64> {
        self.0.control_lower()
    }
    fn control_upper(&self) -> Vector1<f64> {
        self.0.control_upper()
    }
    fn nominal_control(&self) -> Vector1<f64> {
        self.0.nominal_control()
    }
}

#[test]
fn a_relative_error_of_1e_4_in_one_entry_is_caught_and_located() {
    let broken = Broken(Pendulum::new(PendulumParams::default()).unwrap());
    let x = Vector2::new(1.0, 0.5);
    let r = check_jacobians(
        &broken,
        &x,
        &Vector1::new(0.5),
        DEFAULT_EPS,
        DEFAULT_ABS_FLOOR,
    )
    .unwrap();
    assert!(r.fx.error > 5e-5 && r.fx.error < 2e-4, "{r:?}");
    assert_eq!((r.fx.row, r.fx.col), (1, 0));
    assert!(r.fu.error < 1e-8);
}

#[test]
fn metric_is_relative_above_the_floor_and_absolute_below() {
    let a = SMatrix::<f64, 1, 3>::new(1.0, 1e-9, 5.0);
    let b = SMatrix::<f64, 1, 3>::new(1.0 + 1e-6, 2e-9, 5.0);
    let e = max_relative_error(&a, &b, 1e-6);
    // Entry 1: |1e-9| / 1e-6 = 1e-3 beats entry 0's ≈ 1e-6.
    assert_eq!(e.col, 1);
    assert!((e.error - 1e-3).abs() < 1e-12);
    let e = max_relative_error(&a, &b, 1e-12);
    assert!((e.error - 0.5).abs() < 1e-12);
    let nan = SMatrix::<f64, 1, 3>::new(1.0, f64::NAN, 5.0);
    assert_eq!(max_relative_error(&nan, &b, 1e-6).error, f64::INFINITY);
}

#[test]
fn bad_checker_input_is_an_error() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let x = Vector2::new(0.1, 0.0);
    let u = Vector1::new(0.0);
    for eps in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            finite_difference_jacobians(&p, &x, &u, eps),
            Err(DynamicsError::InvalidParameter { field: "eps", .. })
        ));
    }
    assert!(check_jacobians(&p, &x, &u, DEFAULT_EPS, 0.0).is_err());
    assert!(
        finite_difference_jacobians(&p, &Vector2::new(f64::NAN, 0.0), &u, DEFAULT_EPS).is_err()
    );
    assert!(finite_difference_jacobians(&p, &x, &Vector1::new(f64::NAN), DEFAULT_EPS).is_err());
}
