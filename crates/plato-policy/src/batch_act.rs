//! The batched action of a [`GaussianMlp`]: the network's forward pass for
//! many observations at once, bit for bit the same as one
//! [`act`](crate::Policy::act) per observation.

use faer::traits::pulp::{Arch, Simd, WithSimd};
use nalgebra::SVector;

use crate::action::GaussianAction;
use crate::error::PolicyError;
use crate::mlp::{GaussianMlp, first_non_finite, with_scratch};

impl<const NU: usize> GaussianMlp<NU> {
    /// [`Policy::act_batch`](crate::Policy::act_batch) of the network: each
    /// layer is one sweep over its weights for all observations (every
    /// group of four weight columns is applied to every observation while
    /// it is in cache), with the per-observation arithmetic of
    /// [`act`](crate::Policy::act) in the same order, so every action and
    /// every error is the one `act` returns. The loops are compiled for the
    /// CPU's vector width (pulp's runtime dispatch; only the width changes,
    /// no fused multiply-adds). The per-thread scratch buffer grows to
    /// `actions.len()` times the network's activations once.
    pub(crate) fn act_batch_impl(
        &self,
        observations: &[f64],
        actions: &mut [Result<GaussianAction<NU>, PolicyError>],
    ) -> Result<(), PolicyError> {
        let d = self.observation_dim;
        let n = actions.len();
        if observations.len() != n * d {
            return Err(PolicyError::DimensionMismatch {
                what: "observations (batch: actions.len() * observation_dim)",
                expected: n * d,
                found: observations.len(),
            });
        }
        for (a, o) in actions.iter_mut().zip(observations.chunks_exact(d)) {
            *a = self.check_observation(o).map(|()| GaussianAction {
                mean: SVector::zeros(),
                covariance: self.covariance,
            });
        }
        with_scratch(n * self.forward_len(), |buf| {
            Arch::new().dispatch(BatchForward {
                model: self,
                observations,
                actions,
                buf,
            })
        });
        Ok(())
    }
}

/// The arguments of [`forward_batch`], run through pulp's runtime dispatch.
struct BatchForward<'a, const NU: usize> {
    model: &'a GaussianMlp<NU>,
    observations: &'a [f64],
    actions: &'a mut [Result<GaussianAction<NU>, PolicyError>],
    buf: &'a mut [f64],
}

impl<const NU: usize> WithSimd for BatchForward<'_, NU> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> Self::Output {
        forward_batch(self.model, self.observations, self.actions, self.buf);
    }
}

/// The forward pass of every observation whose action is still `Ok`, into
/// `buf` (layer by layer, each layer `n × width`, observation-major), and
/// the means or the first error of each, as [`GaussianMlp::forward_into`]
/// and `finish_action` find them.
#[inline(always)]
fn forward_batch<const NU: usize>(
    model: &GaussianMlp<NU>,
    observations: &[f64],
    actions: &mut [Result<GaussianAction<NU>, PolicyError>],
    buf: &mut [f64],
) {
    let d = model.observation_dim;
    let n = actions.len();
    let norm = &model.norm;
    let (x0, _) = buf.split_at_mut(n * d);
    for ((x, o), a) in x0
        .chunks_exact_mut(d)
        .zip(observations.chunks_exact(d))
        .zip(actions.iter_mut())
    {
        for (((xi, oi), m), s) in x
            .iter_mut()
            .zip(o)
            .zip(&norm.input_mean)
            .zip(&norm.input_inv_std)
        {
            *xi = (oi - m) * s;
        }
        if let (Ok(_), Some(index)) = (&a, first_non_finite(x)) {
            *a = Err(PolicyError::NonFinite {
                what: "whitened observation",
                index,
            });
        }
    }
    let n_layers = model.sizes.len() - 1;
    let mut start = 0;
    for l in 0..n_layers {
        let (fan_in, fan_out) = (model.sizes[l], model.sizes[l + 1]);
        let off = model.offsets[l];
        let w = &model.params[off..off + fan_in * fan_out];
        let b = &model.params[off + fan_in * fan_out..off + fan_in * fan_out + fan_out];
        let (done, rest) = buf.split_at_mut(n * (start + fan_in));
        let x = &done[n * start..];
        let z = &mut rest[..n * fan_out];
        affine_batch(w, b, x, z, fan_in);
        for (zs, a) in z.chunks_exact_mut(fan_out).zip(actions.iter_mut()) {
            if let (Ok(_), Some(i)) = (&a, first_non_finite(zs)) {
                *a = Err(PolicyError::NonFinite {
                    what: "pre-activation",
                    index: start + fan_in - d + i,
                });
            }
            if l + 1 < n_layers {
                let act = model.config.activation;
                zs.iter_mut().for_each(|v| *v = act.apply(*v));
            }
        }
        start += fan_in;
    }
    let y = &buf[n * start..n * (start + NU)];
    for (ys, a) in y.chunks_exact(NU).zip(actions.iter_mut()) {
        if a.is_ok() {
            let mean = SVector::<f64, NU>::from_fn(|k, _| {
                norm.output_mean[k] + norm.output_std[k] * ys[k]
            });
            *a = model.finish_action(mean);
        }
    }
}

/// `z_s ← b + W x_s` for every observation `s` (`x` is `n × fan_in`, `z`
/// is `n × out`, observation-major), with exactly the arithmetic of
/// [`affine`](crate::mlp::affine) for each: four columns per sweep over
/// `z_s` in the same grouping, then the remaining columns one by one,
/// skipping zero inputs.
#[inline(always)]
fn affine_batch(w: &[f64], b: &[f64], x: &[f64], z: &mut [f64], fan_in: usize) {
    let out = b.len();
    for zs in z.chunks_exact_mut(out) {
        zs.copy_from_slice(b);
    }
    let groups = fan_in / 4;
    for (g, c4) in w.chunks_exact(4 * out).enumerate() {
        let (c0, rest) = c4.split_at(out);
        let (c1, rest) = rest.split_at(out);
        let (c2, c3) = rest.split_at(out);
        for (zs, xs) in z.chunks_exact_mut(out).zip(x.chunks_exact(fan_in)) {
            let x4 = &xs[4 * g..4 * g + 4];
            let (x0, x1, x2, x3) = (x4[0], x4[1], x4[2], x4[3]);
            for ((((zi, a), b), c), d) in zs.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
                *zi += x0 * a + x1 * b + x2 * c + x3 * d;
            }
        }
    }
    for (j, col) in w.chunks_exact(out).enumerate().skip(4 * groups) {
        for (zs, xs) in z.chunks_exact_mut(out).zip(x.chunks_exact(fan_in)) {
            let xj = xs[j];
            if xj != 0.0 {
                for (zi, wi) in zs.iter_mut().zip(col) {
                    *zi += xj * wi;
                }
            }
        }
    }
}
