//! Configuration validation, serde, and argument errors.

use nalgebra::{SMatrix, SVector, Vector2};
use plato_ilqg::{
    ActionPrior, Ilqg, IlqgConfig, IlqgError, LinearGaussianPrior, Problem, QuadraticCost,
    RegularisationKind,
};

use crate::systems::LinearSystem;

fn field_of(cfg: IlqgConfig) -> &'static str {
    match cfg.validate() {
        Err(IlqgError::InvalidParameter { field, .. }) => field,
        other => panic!("expected an invalid parameter, got {other:?}"),
    }
}

#[test]
fn default_config_is_valid_and_each_bad_field_is_named() {
    IlqgConfig::default().validate().unwrap();
    let d = IlqgConfig::default;
    let cases: Vec<(IlqgConfig, &str)> = vec![
        (
            IlqgConfig {
                max_iterations: 0,
                ..d()
            },
            "max_iterations",
        ),
        (
            IlqgConfig {
                cost_tolerance_relative: -1.0,
                ..d()
            },
            "cost_tolerance_relative",
        ),
        (
            IlqgConfig {
                cost_tolerance_absolute: f64::NAN,
                ..d()
            },
            "cost_tolerance_absolute",
        ),
        (
            IlqgConfig {
                gradient_tolerance: f64::INFINITY,
                ..d()
            },
            "gradient_tolerance",
        ),
        (
            IlqgConfig {
                temperature: -0.5,
                ..d()
            },
            "temperature",
        ),
        (
            IlqgConfig {
                time_budget: Some(0.0),
                ..d()
            },
            "time_budget",
        ),
        (
            {
                let mut c = d();
                c.regularisation.initial = -1.0;
                c
            },
            "regularisation.initial",
        ),
        (
            {
                let mut c = d();
                c.regularisation.min = 0.0;
                c
            },
            "regularisation.min",
        ),
        (
            {
                let mut c = d();
                c.regularisation.max = 1e-9;
                c
            },
            "regularisation.max",
        ),
        (
            {
                let mut c = d();
                c.regularisation.factor = 1.0;
                c
            },
            "regularisation.factor",
        ),
        (
            {
                let mut c = d();
                c.line_search.initial_step = 1.5;
                c
            },
            "line_search.initial_step",
        ),
        (
            {
                let mut c = d();
                c.line_search.factor = 1.0;
                c
            },
            "line_search.factor",
        ),
        (
            {
                let mut c = d();
                c.line_search.min_step = 2.0;
                c
            },
            "line_search.min_step",
        ),
        (
            {
                let mut c = d();
                c.line_search.armijo = 0.0;
                c
            },
            "line_search.armijo",
        ),
        (
            {
                let mut c = d();
                c.box_qp.max_iterations = 0;
                c
            },
            "box_qp.max_iterations",
        ),
        (
            {
                let mut c = d();
                c.box_qp.gradient_tolerance = -1.0;
                c
            },
            "box_qp.gradient_tolerance",
        ),
    ];
    for (cfg, field) in cases {
        assert_eq!(field_of(cfg), field);
        assert!(matches!(
            Ilqg::<2, 2, 1>::new(10, cfg),
            Err(IlqgError::InvalidParameter { .. })
        ));
    }
    let msg = IlqgError::InvalidParameter {
        field: "line_search.factor",
        value: 1.0,
        allowed: "in (0, 1)",
    }
    .to_string();
    assert!(
        msg.contains("line_search.factor") && msg.contains("in (0, 1)"),
        "{msg}"
    );
}

#[test]
fn config_round_trips_through_serde_and_accepts_partial_files() {
    let mut cfg = IlqgConfig {
        time_budget: Some(0.002),
        temperature: 0.3,
        ..Default::default()
    };
    cfg.regularisation.kind = RegularisationKind::State;
    let json = serde_json::to_string(&cfg).unwrap();
    assert_eq!(serde_json::from_str::<IlqgConfig>(&json).unwrap(), cfg);
    let text = toml::to_string(&cfg).unwrap();
    assert_eq!(toml::from_str::<IlqgConfig>(&text).unwrap(), cfg);
    let partial: IlqgConfig =
        toml::from_str("max_iterations = 7\n[regularisation]\nkind = \"state\"\n").unwrap();
    assert_eq!(partial.max_iterations, 7);
    assert_eq!(partial.regularisation.kind, RegularisationKind::State);
    assert_eq!(partial.line_search, IlqgConfig::default().line_search);
    assert!(toml::from_str::<IlqgConfig>("max_iteration = 7\n").is_err());
}

fn double_integrator() -> LinearSystem<2, 1> {
    LinearSystem {
        a: SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0),
        b: SMatrix::<f64, 2, 1>::new(0.005, 0.1),
        c: SVector::zeros(),
        lower: SVector::repeat(-1.0),
        upper: SVector::repeat(1.0),
    }
}

#[test]
fn bad_arguments_are_errors_not_panics() {
    let sys = double_integrator();
    let cost = QuadraticCost::diagonal(
        sys.clone(),
        Vector2::new(1.0, 0.0),
        SVector::zeros(),
        Vector2::new(1.0, 0.1),
        SVector::<f64, 1>::new(0.01),
        Vector2::new(10.0, 1.0),
    )
    .unwrap();
    assert!(matches!(
        Ilqg::<2, 2, 1>::new(0, IlqgConfig::default()),
        Err(IlqgError::InvalidParameter {
            field: "horizon",
            ..
        })
    ));
    let mut solver = Ilqg::<2, 2, 1>::new(10, IlqgConfig::default()).unwrap();
    // λ is validated where the problem is built.
    for lambda in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Problem::new(&sys, &cost, &(), lambda),
            Err(IlqgError::InvalidParameter {
                field: "lambda",
                ..
            })
        ));
    }
    let x0 = Vector2::zeros();
    // A failed start returns no session (nothing to iterate).
    let problem = Problem::without_prior(&sys, &cost);
    assert_eq!(
        solver
            .start(problem, &Vector2::new(0.0, f64::INFINITY), None)
            .unwrap_err(),
        IlqgError::NonFiniteInitialState
    );
    let short = vec![SVector::<f64, 1>::zeros(); 3];
    assert_eq!(
        solver
            .solve(Problem::without_prior(&sys, &cost), &x0, Some(&short))
            .unwrap_err(),
        IlqgError::LengthMismatch {
            field: "initial_controls",
            expected: 10,
            got: 3
        }
    );
    assert_eq!(
        solver
            .solve(
                Problem::without_prior(&sys, &cost),
                &Vector2::new(f64::NAN, 0.0),
                None
            )
            .unwrap_err(),
        IlqgError::NonFiniteInitialState
    );
    let mut nan_controls = vec![SVector::<f64, 1>::zeros(); 10];
    nan_controls[4][0] = f64::NAN;
    assert!(matches!(
        solver.solve(
            Problem::without_prior(&sys, &cost),
            &x0,
            Some(&nan_controls)
        ),
        Err(IlqgError::NonFinite { knot: 4, .. })
    ));
    // Out-of-box initial controls are clamped, not rejected.
    let big = vec![SVector::<f64, 1>::repeat(50.0); 10];
    let sol = solver
        .solve(Problem::without_prior(&sys, &cost), &x0, Some(&big))
        .unwrap();
    assert!(sol.controls.iter().all(|u| u[0].abs() <= 1.0));
}

#[test]
fn priors_and_costs_validate_their_matrices() {
    let mu = SVector::<f64, 2>::zeros();
    let indefinite = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, -1.0);
    assert_eq!(
        ActionPrior::new(mu, indefinite).unwrap_err(),
        IlqgError::NotPositiveDefinite {
            field: "covariance"
        }
    );
    let asymmetric = SMatrix::<f64, 2, 2>::new(1.0, 0.5, 0.0, 1.0);
    assert!(ActionPrior::new(mu, asymmetric).is_err());
    assert!(ActionPrior::new(SVector::<f64, 2>::new(f64::NAN, 0.0), SMatrix::identity()).is_err());
    let p = ActionPrior::from_precision(mu, SMatrix::<f64, 2, 2>::identity() * 4.0).unwrap();
    assert!((p.covariance() - SMatrix::<f64, 2, 2>::identity() * 0.25).amax() < 1e-15);
    assert!(matches!(
        LinearGaussianPrior::<2, 2, 2>::new(
            vec![mu; 3],
            vec![SMatrix::zeros(); 2],
            vec![SVector::zeros(); 3],
            vec![SMatrix::identity(); 3]
        ),
        Err(IlqgError::LengthMismatch {
            field: "gains",
            expected: 3,
            got: 2
        })
    ));
    let sys = double_integrator();
    let q_bad = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 0.0, 1.0);
    assert_eq!(
        QuadraticCost::new(
            sys.clone(),
            SVector::zeros(),
            SVector::zeros(),
            q_bad,
            SMatrix::identity(),
            SMatrix::identity()
        )
        .unwrap_err(),
        IlqgError::NotPositiveDefinite { field: "q" }
    );
    assert!(
        QuadraticCost::diagonal(
            sys,
            SVector::zeros(),
            SVector::zeros(),
            Vector2::new(-1.0, 1.0),
            SVector::repeat(1.0),
            Vector2::new(1.0, 1.0)
        )
        .is_err()
    );
}
