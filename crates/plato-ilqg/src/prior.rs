//! KL priors on the controller: none, a Gaussian on the first action, or a
//! linear-Gaussian policy per knot; the closed-form Gaussian KL divergence.

use nalgebra::{Cholesky, SMatrix, SVector};
use plato_dynamics::Dynamics;

use crate::cost::StageExpansion;
use crate::error::IlqgError;

/// State feedback of a prior's mean: `μ_p(x) = mean + gain (x ⊖ reference)`.
#[derive(Debug, Clone, Copy)]
pub struct PriorFeedback<'a, const NX: usize, const NDX: usize, const NU: usize> {
    /// Gain `K_p` (`NU × NDX`).
    pub gain: &'a SMatrix<f64, NU, NDX>,
    /// Reference state `x_ref`.
    pub reference: &'a SVector<f64, NX>,
}

/// The prior `p_t(u | x) = N(μ_p(x), Σ_p)` at one knot, borrowed from the
/// prior (no allocation).
#[derive(Debug, Clone, Copy)]
pub struct PriorTerm<'a, const NX: usize, const NDX: usize, const NU: usize> {
    /// Mean at the reference state (the whole mean if `feedback` is `None`).
    pub mean: &'a SVector<f64, NU>,
    /// Optional state feedback of the mean.
    pub feedback: Option<PriorFeedback<'a, NX, NDX, NU>>,
    /// Precision `P = Σ_p⁻¹`.
    pub precision: &'a SMatrix<f64, NU, NU>,
    /// Covariance `Σ_p`.
    pub covariance: &'a SMatrix<f64, NU, NU>,
}

impl<const NX: usize, const NDX: usize, const NU: usize> PriorTerm<'_, NX, NDX, NU> {
    /// Prior mean `μ_p(x)` at state `x`.
    pub fn mean_at<D>(&self, dynamics: &D, x: &SVector<f64, NX>) -> SVector<f64, NU>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        match &self.feedback {
            None => *self.mean,
            Some(f) => self.mean + f.gain * dynamics.difference(f.reference, x),
        }
    }
}

/// A prior the controller is pulled towards by `λ KL(π_t ‖ p_t)`.
///
/// [`KlPrior::term`] yields, per knot, the prior `N(μ_p(x), Σ_p)` or `None`
/// (no prior at that knot). The solver adds
/// `λ/2 (u − μ_p(x))ᵀ Σ_p⁻¹ (u − μ_p(x))` to the stage cost of knots with a
/// prior (see the crate docs for the derivation) and gives them the entropy
/// weight `α + λ`. Implementations must not allocate.
///
/// Implemented by `()` (no prior), [`ActionPrior`] (first action only) and
/// [`LinearGaussianPrior`] (every knot with feedback).
pub trait KlPrior<const NX: usize, const NDX: usize, const NU: usize> {
    /// The prior at `knot` (index inside the horizon), if any.
    fn term(&self, knot: usize) -> Option<PriorTerm<'_, NX, NDX, NU>>;
}

impl<const NX: usize, const NDX: usize, const NU: usize> KlPrior<NX, NDX, NU> for () {
    #[inline]
    fn term(&self, _knot: usize) -> Option<PriorTerm<'_, NX, NDX, NU>> {
        None
    }
}

impl<T, const NX: usize, const NDX: usize, const NU: usize> KlPrior<NX, NDX, NU> for &T
where
    T: KlPrior<NX, NDX, NU> + ?Sized,
{
    #[inline]
    fn term(&self, knot: usize) -> Option<PriorTerm<'_, NX, NDX, NU>> {
        (**self).term(knot)
    }
}

/// Inverse of a symmetric positive-definite matrix through Cholesky,
/// symmetrised; `None` if it is not SPD or not finite.
pub(crate) fn spd_inverse<const N: usize>(m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let chol = Cholesky::new(*m)?;
    let inv = chol.inverse();
    let inv = (inv + inv.transpose()) * 0.5;
    inv.iter().all(|v| v.is_finite()).then_some(inv)
}

fn spd_pair<const N: usize>(
    field: &'static str,
    m: &SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, N, N>, IlqgError> {
    let asym = (m - m.transpose()).amax();
    if asym > 1e-10 * m.amax().max(f64::MIN_POSITIVE) {
        return Err(IlqgError::NotPositiveDefinite { field });
    }
    spd_inverse(&((m + m.transpose()) * 0.5)).ok_or(IlqgError::NotPositiveDefinite { field })
}

fn check_finite<const N: usize>(field: &'static str, v: &SVector<f64, N>) -> Result<(), IlqgError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(IlqgError::InvalidParameter {
            field,
            value: f64::NAN,
            allowed: "finite components",
        })
    }
}

/// Gaussian prior `N(mean, covariance)` on the FIRST control of the horizon
/// only: PLATO's learner `π_θ(u | o_t)` at the current observation. Its
/// precision is computed once at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionPrior<const NU: usize> {
    mean: SVector<f64, NU>,
    covariance: SMatrix<f64, NU, NU>,
    precision: SMatrix<f64, NU, NU>,
}

impl<const NU: usize> ActionPrior<NU> {
    /// Prior with the given mean (control units) and covariance (squared
    /// control units; symmetric positive definite).
    pub fn new(
        mean: SVector<f64, NU>,
        covariance: SMatrix<f64, NU, NU>,
    ) -> Result<Self, IlqgError> {
        check_finite("mean", &mean)?;
        let precision = spd_pair("covariance", &covariance)?;
        Ok(Self {
            mean,
            covariance: (covariance + covariance.transpose()) * 0.5,
            precision,
        })
    }

    /// Prior given by its precision (inverse covariance) instead.
    pub fn from_precision(
        mean: SVector<f64, NU>,
        precision: SMatrix<f64, NU, NU>,
    ) -> Result<Self, IlqgError> {
        check_finite("mean", &mean)?;
        let covariance = spd_pair("precision", &precision)?;
        Ok(Self {
            mean,
            covariance,
            precision: (precision + precision.transpose()) * 0.5,
        })
    }

    /// Mean.
    pub fn mean(&self) -> &SVector<f64, NU> {
        &self.mean
    }

    /// Covariance `Σ_p`.
    pub fn covariance(&self) -> &SMatrix<f64, NU, NU> {
        &self.covariance
    }

    /// Precision `Σ_p⁻¹`.
    pub fn precision(&self) -> &SMatrix<f64, NU, NU> {
        &self.precision
    }
}

impl<const NX: usize, const NDX: usize, const NU: usize> KlPrior<NX, NDX, NU> for ActionPrior<NU> {
    #[inline]
    fn term(&self, knot: usize) -> Option<PriorTerm<'_, NX, NDX, NU>> {
        (knot == 0).then_some(PriorTerm {
            mean: &self.mean,
            feedback: None,
            precision: &self.precision,
            covariance: &self.covariance,
        })
    }
}

/// A linear-Gaussian policy prior per knot,
/// `p_t(u | x) = N(k_t + K_t (x ⊖ x_ref,t), Σ_t)` (MPC-GPS: the learner
/// linearised along the previous rollout). Knots at or past [`len`](Self::len)
/// have no prior.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearGaussianPrior<const NX: usize, const NDX: usize, const NU: usize> {
    means: Vec<SVector<f64, NU>>,
    gains: Vec<SMatrix<f64, NU, NDX>>,
    references: Vec<SVector<f64, NX>>,
    covariances: Vec<SMatrix<f64, NU, NU>>,
    precisions: Vec<SMatrix<f64, NU, NU>>,
}

impl<const NX: usize, const NDX: usize, const NU: usize> LinearGaussianPrior<NX, NDX, NU> {
    /// Prior over `knots` knots, all initialised to the given mean, zero
    /// gain, the given reference state and covariance; update knots in place
    /// with [`set_knot`](Self::set_knot).
    pub fn uniform(
        knots: usize,
        mean: SVector<f64, NU>,
        reference: SVector<f64, NX>,
        covariance: SMatrix<f64, NU, NU>,
    ) -> Result<Self, IlqgError> {
        check_finite("mean", &mean)?;
        check_finite("reference", &reference)?;
        let precision = spd_pair("covariance", &covariance)?;
        let covariance = (covariance + covariance.transpose()) * 0.5;
        Ok(Self {
            means: vec![mean; knots],
            gains: vec![SMatrix::zeros(); knots],
            references: vec![reference; knots],
            covariances: vec![covariance; knots],
            precisions: vec![precision; knots],
        })
    }

    /// Prior from per-knot means `k_t`, gains `K_t`, references `x_ref,t`
    /// and covariances `Σ_t` (all of the same length).
    pub fn new(
        means: Vec<SVector<f64, NU>>,
        gains: Vec<SMatrix<f64, NU, NDX>>,
        references: Vec<SVector<f64, NX>>,
        covariances: Vec<SMatrix<f64, NU, NU>>,
    ) -> Result<Self, IlqgError> {
        let n = means.len();
        for (field, len) in [
            ("gains", gains.len()),
            ("references", references.len()),
            ("covariances", covariances.len()),
        ] {
            if len != n {
                return Err(IlqgError::LengthMismatch {
                    field,
                    expected: n,
                    got: len,
                });
            }
        }
        let mut prior = Self {
            precisions: covariances.clone(),
            means,
            gains,
            references,
            covariances,
        };
        for t in 0..n {
            let (m, g, r, c) = (
                prior.means[t],
                prior.gains[t],
                prior.references[t],
                prior.covariances[t],
            );
            prior.set_knot(t, m, g, r, c)?;
        }
        Ok(prior)
    }

    /// Replaces knot `t` (must be `< len()`).
    pub fn set_knot(
        &mut self,
        t: usize,
        mean: SVector<f64, NU>,
        gain: SMatrix<f64, NU, NDX>,
        reference: SVector<f64, NX>,
        covariance: SMatrix<f64, NU, NU>,
    ) -> Result<(), IlqgError> {
        if t >= self.means.len() {
            return Err(IlqgError::InvalidParameter {
                field: "t",
                value: t as f64,
                allowed: "< number of knots of the prior",
            });
        }
        check_finite("mean", &mean)?;
        check_finite("reference", &reference)?;
        if !gain.iter().all(|v| v.is_finite()) {
            return Err(IlqgError::InvalidParameter {
                field: "gain",
                value: f64::NAN,
                allowed: "finite entries",
            });
        }
        let precision = spd_pair("covariance", &covariance)?;
        self.means[t] = mean;
        self.gains[t] = gain;
        self.references[t] = reference;
        self.covariances[t] = (covariance + covariance.transpose()) * 0.5;
        self.precisions[t] = precision;
        Ok(())
    }

    /// Number of knots carrying a prior.
    pub fn len(&self) -> usize {
        self.means.len()
    }

    /// Whether no knot carries a prior.
    pub fn is_empty(&self) -> bool {
        self.means.is_empty()
    }
}

impl<const NX: usize, const NDX: usize, const NU: usize> KlPrior<NX, NDX, NU>
    for LinearGaussianPrior<NX, NDX, NU>
{
    #[inline]
    fn term(&self, knot: usize) -> Option<PriorTerm<'_, NX, NDX, NU>> {
        if knot >= self.means.len() {
            return None;
        }
        Some(PriorTerm {
            mean: &self.means[knot],
            feedback: Some(PriorFeedback {
                gain: &self.gains[knot],
                reference: &self.references[knot],
            }),
            precision: &self.precisions[knot],
            covariance: &self.covariances[knot],
        })
    }
}

/// The KL penalty `λ/2 (u − μ_p(x))ᵀ Σ_p⁻¹ (u − μ_p(x))` that a prior adds
/// to the stage cost (the part of `λ KL(π ‖ p)` that depends on the
/// controller mean).
pub fn prior_penalty<D, const NX: usize, const NDX: usize, const NU: usize>(
    dynamics: &D,
    term: &PriorTerm<'_, NX, NDX, NU>,
    lambda: f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
) -> f64
where
    D: Dynamics<NX, NDX, NU> + ?Sized,
{
    let r = u - term.mean_at(dynamics, x);
    0.5 * lambda * r.dot(&(term.precision * r))
}

/// Adds the expansion of [`prior_penalty`] at `(x, u)` to `out` and returns
/// the penalty. With `r = u − μ_p(x)` and `P = Σ_p⁻¹`:
/// `lu += λ P r`, `luu += λ P`, and with feedback gain `K_p`:
/// `lx −= λ K_pᵀ P r`, `lxx += λ K_pᵀ P K_p`, `lux −= λ P K_p`. The Jacobian
/// of `x ⊖ x_ref` is taken as the identity (exact on vector spaces).
pub fn prior_penalty_expansion<D, const NX: usize, const NDX: usize, const NU: usize>(
    dynamics: &D,
    term: &PriorTerm<'_, NX, NDX, NU>,
    lambda: f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    out: &mut StageExpansion<NDX, NU>,
) -> f64
where
    D: Dynamics<NX, NDX, NU> + ?Sized,
{
    let r = u - term.mean_at(dynamics, x);
    let lp = term.precision * lambda;
    let lpr = lp * r;
    out.lu += lpr;
    out.luu += lp;
    if let Some(f) = &term.feedback {
        let lpk = lp * f.gain;
        out.lx -= f.gain.tr_mul(&lpr);
        out.lxx += f.gain.tr_mul(&lpk);
        out.lux -= lpk;
    }
    0.5 * r.dot(&lpr)
}

/// Closed-form `KL(N(μ₀, Σ₀) ‖ N(μ₁, Σ₁))`
/// `= ½ [tr(Σ₁⁻¹ Σ₀) + (μ₁ − μ₀)ᵀ Σ₁⁻¹ (μ₁ − μ₀) − N + ln det Σ₁ − ln det Σ₀]`,
/// in nats.
///
/// Returns `+∞` if either covariance is not symmetric positive definite or an
/// input is not finite (the divergence from or to a degenerate Gaussian is
/// unbounded); never NaN. The result is clamped at 0 against rounding.
pub fn gaussian_kl<const N: usize>(
    mu0: &SVector<f64, N>,
    sigma0: &SMatrix<f64, N, N>,
    mu1: &SVector<f64, N>,
    sigma1: &SMatrix<f64, N, N>,
) -> f64 {
    let finite = mu0.iter().chain(mu1.iter()).all(|v| v.is_finite())
        && sigma0.iter().chain(sigma1.iter()).all(|v| v.is_finite());
    if !finite {
        return f64::INFINITY;
    }
    let (Some(c0), Some(c1)) = (
        Cholesky::new((sigma0 + sigma0.transpose()) * 0.5),
        Cholesky::new((sigma1 + sigma1.transpose()) * 0.5),
    ) else {
        return f64::INFINITY;
    };
    let l0 = c0.l();
    let l1 = c1.l();
    // ln det Σ = 2 Σ ln L_ii.
    let mut log_det_ratio = 0.0;
    for i in 0..N {
        log_det_ratio += 2.0 * (l1[(i, i)].ln() - l0[(i, i)].ln());
    }
    // tr(Σ₁⁻¹ Σ₀) = ‖L₁⁻¹ L₀‖²_F.
    let Some(a) = l1.solve_lower_triangular(&l0) else {
        return f64::INFINITY;
    };
    let d = mu1 - mu0;
    let Some(z) = l1.solve_lower_triangular(&d) else {
        return f64::INFINITY;
    };
    let kl = 0.5 * (a.norm_squared() + z.norm_squared() - N as f64 + log_det_ratio);
    if kl.is_finite() {
        kl.max(0.0)
    } else {
        f64::INFINITY
    }
}
