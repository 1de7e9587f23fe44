//! Solver configuration (serde-serialisable, validated).

use serde::{Deserialize, Serialize};

use crate::error::{IlqgError, check_range};

/// Where the Levenberg–Marquardt regularisation `μ` enters the backward pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RegularisationKind {
    /// Control-space regularisation: `Q̂uu = Quu + μ I`, `Q̂ux = Qux`.
    /// Cheap, and well scaled when the control Hessian is of order one
    /// relative to `μ`. The default.
    #[default]
    Control,
    /// State-space regularisation (Tassa, Erez & Todorov 2012): the
    /// next value Hessian is replaced by `V'xx + μ I`, which amounts to
    /// `Q̂uu = Quu + μ fuᵀ fu` and `Q̂ux = Qux + μ fuᵀ fx`. It penalises
    /// deviations of the *next state* rather than of the controls, so the
    /// regularised feedback still acts through the dynamics; the strength
    /// is scaled by `fuᵀ fu` (tiny for the quadrotor, whose controls are
    /// rad/s of order 10², so use larger `μ`).
    State,
}

/// Levenberg–Marquardt regularisation schedule of the backward pass.
///
/// On a failed factorisation or line search, `μ ← max(min, μ · factor)`;
/// after an accepted step, `μ ← μ / factor`, and to 0 once it drops below
/// `min`. Past `max` the solver gives up (keeping the best plan found).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegularisationConfig {
    /// Where `μ` is added.
    pub kind: RegularisationKind,
    /// `μ` at the start of a solve, `>= 0` (units of the control Hessian).
    pub initial: f64,
    /// Smallest non-zero `μ`, `> 0`.
    pub min: f64,
    /// Largest `μ` before giving up, `> min`.
    pub max: f64,
    /// Multiplicative increase/decrease factor, `> 1`.
    pub factor: f64,
}

impl Default for RegularisationConfig {
    fn default() -> Self {
        Self {
            kind: RegularisationKind::Control,
            initial: 0.0,
            min: 1e-8,
            max: 1e10,
            factor: 10.0,
        }
    }
}

/// Backtracking line search of the forward pass.
///
/// Steps tried: `initial_step, initial_step·factor, ...` down to `min_step`.
/// A step `a` is accepted when the actual decrease of the objective is at
/// least `armijo` times the decrease predicted by the backward pass,
/// `−(a ΔV₁ + a²/2 ΔV₂)` (Armijo sufficient-decrease test).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LineSearchConfig {
    /// First step tried, in `(0, 1]`.
    pub initial_step: f64,
    /// Backtracking factor, in `(0, 1)`.
    pub factor: f64,
    /// Smallest step tried, in `(0, initial_step]`.
    pub min_step: f64,
    /// Armijo constant `c₁`, in `(0, 1)`.
    pub armijo: f64,
}

impl Default for LineSearchConfig {
    fn default() -> Self {
        Self {
            initial_step: 1.0,
            factor: 0.5,
            min_step: 1.0 / 1024.0,
            armijo: 1e-4,
        }
    }
}

/// Projected-Newton box QP solved at every knot when controls hit their
/// limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxQpConfig {
    /// Newton iterations per QP, `>= 1`.
    pub max_iterations: usize,
    /// Stop when the norm of the free gradient is below this, `>= 0`.
    pub gradient_tolerance: f64,
}

impl Default for BoxQpConfig {
    fn default() -> Self {
        Self {
            max_iterations: 20,
            gradient_tolerance: 1e-10,
        }
    }
}

/// Configuration of [`Ilqg`](crate::Ilqg).
///
/// All fields have defaults (`#[serde(default)]`), so a TOML/JSON file only
/// needs the fields it changes. [`IlqgConfig::validate`] names the first
/// offending field and its allowed range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IlqgConfig {
    /// Maximum number of iterations (backward pass + line search), `>= 1`.
    pub max_iterations: usize,
    /// Converged when an accepted step improves the objective by less than
    /// `cost_tolerance_absolute + cost_tolerance_relative · |J|`; `>= 0`.
    pub cost_tolerance_relative: f64,
    /// See `cost_tolerance_relative`; `>= 0`, in cost units.
    pub cost_tolerance_absolute: f64,
    /// Converged when the feed-forward step is small:
    /// `mean_t max_i |k_t,i| / (|u_t,i| + 1) < gradient_tolerance`; `>= 0`.
    pub gradient_tolerance: f64,
    /// Levenberg–Marquardt schedule.
    pub regularisation: RegularisationConfig,
    /// Backtracking line search.
    pub line_search: LineSearchConfig,
    /// Box QP used under control limits.
    pub box_qp: BoxQpConfig,
    /// Entropy weight `α >= 0` of the max-entropy objective: the controller
    /// covariance is `(α + λ_t) Q̃uu⁻¹` (so `α = 0` without a prior gives a
    /// deterministic controller, `Σ_t = 0`). Default 1.
    pub temperature: f64,
    /// Optional wall-time budget per solve, seconds, `> 0`. Checked after
    /// each iteration (a solve may overrun by one iteration).
    pub time_budget: Option<f64>,
}

impl Default for IlqgConfig {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            cost_tolerance_relative: 1e-9,
            cost_tolerance_absolute: 1e-12,
            gradient_tolerance: 1e-9,
            regularisation: RegularisationConfig::default(),
            line_search: LineSearchConfig::default(),
            box_qp: BoxQpConfig::default(),
            temperature: 1.0,
            time_budget: None,
        }
    }
}

impl IlqgConfig {
    /// Checks every field; the error names the first offending field and its
    /// allowed range.
    pub fn validate(&self) -> Result<(), IlqgError> {
        if self.max_iterations == 0 {
            return Err(IlqgError::InvalidParameter {
                field: "max_iterations",
                value: 0.0,
                allowed: ">= 1",
            });
        }
        let c = self;
        check_range(
            "cost_tolerance_relative",
            c.cost_tolerance_relative,
            c.cost_tolerance_relative >= 0.0,
            ">= 0 and finite",
        )?;
        check_range(
            "cost_tolerance_absolute",
            c.cost_tolerance_absolute,
            c.cost_tolerance_absolute >= 0.0,
            ">= 0 and finite",
        )?;
        check_range(
            "gradient_tolerance",
            c.gradient_tolerance,
            c.gradient_tolerance >= 0.0,
            ">= 0 and finite",
        )?;
        c.regularisation.check()?;
        c.line_search.check()?;
        c.box_qp.check()?;
        check_range(
            "temperature",
            c.temperature,
            c.temperature >= 0.0,
            ">= 0 and finite",
        )?;
        if let Some(t) = c.time_budget {
            check_range("time_budget", t, t > 0.0, "> 0 seconds and finite")?;
        }
        Ok(())
    }
}

impl RegularisationConfig {
    /// The checks of [`IlqgConfig::validate`] on the `regularisation` fields.
    fn check(&self) -> Result<(), IlqgError> {
        let r = self;
        check_range(
            "regularisation.initial",
            r.initial,
            r.initial >= 0.0,
            ">= 0 and finite",
        )?;
        check_range("regularisation.min", r.min, r.min > 0.0, "> 0 and finite")?;
        check_range(
            "regularisation.max",
            r.max,
            r.max > r.min,
            "> regularisation.min and finite",
        )?;
        check_range(
            "regularisation.factor",
            r.factor,
            r.factor > 1.0,
            "> 1 and finite",
        )?;
        Ok(())
    }
}

impl LineSearchConfig {
    /// The checks of [`IlqgConfig::validate`] on the `line_search` fields.
    fn check(&self) -> Result<(), IlqgError> {
        let l = self;
        check_range(
            "line_search.initial_step",
            l.initial_step,
            l.initial_step > 0.0 && l.initial_step <= 1.0,
            "in (0, 1]",
        )?;
        check_range(
            "line_search.factor",
            l.factor,
            l.factor > 0.0 && l.factor < 1.0,
            "in (0, 1)",
        )?;
        check_range(
            "line_search.min_step",
            l.min_step,
            l.min_step > 0.0 && l.min_step <= l.initial_step,
            "in (0, line_search.initial_step]",
        )?;
        check_range(
            "line_search.armijo",
            l.armijo,
            l.armijo > 0.0 && l.armijo < 1.0,
            "in (0, 1)",
        )?;
        Ok(())
    }
}

impl BoxQpConfig {
    /// The checks of [`IlqgConfig::validate`] on the `box_qp` fields.
    fn check(&self) -> Result<(), IlqgError> {
        if self.max_iterations == 0 {
            return Err(IlqgError::InvalidParameter {
                field: "box_qp.max_iterations",
                value: 0.0,
                allowed: ">= 1",
            });
        }
        check_range(
            "box_qp.gradient_tolerance",
            self.gradient_tolerance,
            self.gradient_tolerance >= 0.0,
            ">= 0 and finite",
        )?;
        Ok(())
    }
}
