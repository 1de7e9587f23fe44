//! The training objective and its gradient over a dataset, through the
//! batched `f64` passes.

use crate::batch::{BatchWork, Inputs};
use crate::dataset::Dataset;
use crate::error::PolicyError;
use crate::mlp::GaussianMlp;

/// Number of samples processed together by [`GaussianMlp::loss`] and
/// [`GaussianMlp::loss_and_gradient`].
const EVAL_CHUNK: usize = 256;

impl<const NU: usize> GaussianMlp<NU> {
    /// The training objective over the whole dataset (see the crate docs):
    /// `L = (1/N) Σ_i (ŷ*_i − ŷ_i)ᵀ P̃_i (ŷ*_i − ŷ_i)` in normalised units,
    /// which equals the raw weighted loss `(1/N) Σ (μ* − μ_θ)ᵀ P (μ* − μ_θ)`
    /// divided by the precision scale `c`. Before the first fit the
    /// normalisation is the identity and `c = 1`. Weight decay is not included.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] or [`PolicyError::EmptyDataset`].
    pub fn loss(&self, data: &Dataset<NU>) -> Result<f64, PolicyError> {
        self.check_data(data)?;
        let mut work = BatchWork::<f64>::new(&self.sizes, EVAL_CHUNK.min(data.len()));
        work.load_weights(&self.params);
        let mut idx = [0usize; EVAL_CHUNK];
        let mut total = 0.0;
        let n = data.len();
        let mut start = 0;
        while start < n {
            let end = (start + EVAL_CHUNK).min(n);
            for (slot, i) in idx.iter_mut().zip(start..end) {
                *slot = i;
            }
            total += work.pass(
                self.pass_model(),
                data,
                &idx[..end - start],
                None,
                Inputs::Whiten,
            );
            start = end;
        }
        Ok(total / n as f64)
    }

    /// The loss over the samples `indices` (mean over them, duplicates
    /// counted) and its gradient with respect to [`parameters`](Self::parameters),
    /// written into `grad` (overwritten). Same batched code path as training;
    /// weight decay is not included.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] for a wrong `grad` length or
    /// dataset dimension, [`PolicyError::EmptyDataset`] for empty `indices`
    /// or data, [`PolicyError::InvalidConfig`] for an index out of range.
    pub fn loss_and_gradient(
        &self,
        data: &Dataset<NU>,
        indices: &[usize],
        grad: &mut [f64],
    ) -> Result<f64, PolicyError> {
        self.check_data(data)?;
        if grad.len() != self.params.len() {
            return Err(PolicyError::DimensionMismatch {
                what: "gradient",
                expected: self.params.len(),
                found: grad.len(),
            });
        }
        if indices.is_empty() {
            return Err(PolicyError::EmptyDataset);
        }
        if let Some(&bad) = indices.iter().find(|&&i| i >= data.len()) {
            return Err(PolicyError::InvalidConfig {
                field: "indices".into(),
                value: bad.to_string(),
                expected: "indices below the dataset length",
            });
        }
        grad.iter_mut().for_each(|g| *g = 0.0);
        let mut work = BatchWork::<f64>::new(&self.sizes, EVAL_CHUNK.min(indices.len()));
        work.load_weights(&self.params);
        let scale = 1.0 / indices.len() as f64;
        let mut total = 0.0;
        for chunk in indices.chunks(EVAL_CHUNK) {
            total += work.pass(self.pass_model(), data, chunk, Some(scale), Inputs::Whiten);
            work.add_gradient_to(grad);
        }
        Ok(total * scale)
    }
}
