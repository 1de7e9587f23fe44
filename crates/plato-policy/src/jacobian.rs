//! The policy Jacobian `∂μ_θ/∂o` by reverse mode through the network.

use nalgebra::DMatrix;

use crate::action::GaussianAction;
use crate::error::PolicyError;
use crate::mlp::{GaussianMlp, with_scratch};

impl<const NU: usize> GaussianMlp<NU> {
    /// The action at `observation` and the Jacobian `∂μ_θ/∂o` (`NU ×
    /// observation_dim`, raw control units per observation unit) written into
    /// `out`, computed by backpropagating each output through the network
    /// (one pass per control). Used to linearise the policy (MPC-GPS).
    ///
    /// `out` must already have shape `NU × observation_dim` (it is not
    /// resized, so no allocation happens). At a ReLU kink the derivative is
    /// taken as 0.
    ///
    /// # Errors
    /// As [`act`](crate::Policy::act), plus [`PolicyError::DimensionMismatch`] if
    /// `out` has the wrong shape.
    pub fn mean_jacobian(
        &self,
        observation: &[f64],
        out: &mut DMatrix<f64>,
    ) -> Result<GaussianAction<NU>, PolicyError> {
        if out.nrows() != NU || out.ncols() != self.observation_dim {
            return Err(PolicyError::DimensionMismatch {
                what: "jacobian output (rows * cols)",
                expected: NU * self.observation_dim,
                found: out.nrows() * out.ncols(),
            });
        }
        self.mean_jacobian_to_slice(observation, out.as_mut_slice())
    }

    /// As [`mean_jacobian`](Self::mean_jacobian), writing the `NU ×
    /// observation_dim` Jacobian column-major into a slice of length
    /// `NU · observation_dim`.
    ///
    /// # Errors
    /// As [`mean_jacobian`](Self::mean_jacobian).
    pub fn mean_jacobian_to_slice(
        &self,
        observation: &[f64],
        out: &mut [f64],
    ) -> Result<GaussianAction<NU>, PolicyError> {
        self.check_observation(observation)?;
        let d = self.observation_dim;
        if out.len() != NU * d {
            return Err(PolicyError::DimensionMismatch {
                what: "jacobian output (rows * cols)",
                expected: NU * d,
                found: out.len(),
            });
        }
        let fwd = self.forward_len();
        let max_w = self.sizes.iter().copied().max().unwrap_or(1);
        let max_wt = self
            .sizes
            .windows(2)
            .map(|w| w[0] * w[1])
            .max()
            .unwrap_or(1);
        let mean = with_scratch(fwd + max_wt + 2 * NU * max_w, |buf| {
            let (acts, rest) = buf.split_at_mut(fwd);
            let mean = self.forward_into(observation, acts)?;
            let (wt, rest) = rest.split_at_mut(max_wt);
            let (ga, gb) = rest.split_at_mut(NU * max_w);
            let g = self.backpropagate_outputs(acts, wt, ga, gb, max_w);
            for k in 0..NU {
                let sk = self.norm.output_std[k];
                let gk = &g[k * max_w..k * max_w + d];
                for (j, (gv, is)) in gk.iter().zip(&self.norm.input_inv_std).enumerate() {
                    out[j * NU + k] = sk * gv * is;
                }
            }
            Ok(mean)
        })?;
        if let Some(index) = out.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "jacobian",
                index,
            });
        }
        self.finish_action(mean)
    }

    /// Reverse mode for all NU outputs at once: `g_k = ∂ŷ_k/∂z_l` for the
    /// pre-activation `z_l` of layer `l`, starting from `e_k` at the output,
    /// down to the whitened input. `acts` holds the forward pass
    /// (`[x0 | a_1 | ... | a_L]`), `wt` room for the largest weight matrix,
    /// `ga` and `gb` room for `NU` gradients of width `max_w` each. Returns
    /// the buffer holding `∂ŷ_k/∂x_0` at `k · max_w`.
    ///
    /// `h_k = W_lᵀ g_k` is formed as a sum of columns of `W_lᵀ` (a
    /// transposed copy, so the loops are contiguous and skip the zeros of
    /// `g_k` that ReLU produces).
    fn backpropagate_outputs<'b>(
        &self,
        acts: &[f64],
        wt: &mut [f64],
        ga: &'b mut [f64],
        gb: &'b mut [f64],
        max_w: usize,
    ) -> &'b [f64] {
        let n_layers = self.sizes.len() - 1;
        let act = self.config.activation;
        let mut g: &mut [f64] = ga;
        let mut h: &mut [f64] = gb;
        for k in 0..NU {
            let gk = &mut g[k * max_w..k * max_w + NU];
            gk.iter_mut().for_each(|v| *v = 0.0);
            gk[k] = 1.0;
        }
        let mut a_end = acts.len() - NU;
        for l in (0..n_layers).rev() {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let off = self.offsets[l];
            let w = &self.params[off..off + fan_in * fan_out];
            let wt = &mut wt[..fan_in * fan_out];
            for (j, col) in w.chunks_exact(fan_out).enumerate() {
                for (i, &v) in col.iter().enumerate() {
                    wt[i * fan_in + j] = v;
                }
            }
            let a_start = a_end - fan_in;
            let a = &acts[a_start..a_end];
            for k in 0..NU {
                let gk = &g[k * max_w..k * max_w + fan_out];
                let hk = &mut h[k * max_w..k * max_w + fan_in];
                hk.iter_mut().for_each(|v| *v = 0.0);
                for (&gi, row) in gk.iter().zip(wt.chunks_exact(fan_in)) {
                    if gi != 0.0 {
                        for (hv, wv) in hk.iter_mut().zip(row) {
                            *hv += gi * wv;
                        }
                    }
                }
                if l > 0 {
                    for (hv, &av) in hk.iter_mut().zip(a) {
                        *hv *= act.derivative(av, av);
                    }
                }
            }
            a_end = a_start;
            std::mem::swap(&mut g, &mut h);
        }
        g
    }
}
