//! The parameter layout of the network: where each layer's weights and
//! biases sit in the flat parameter vector.

/// One layer's place in the parameter vector: the weight block
/// `offset..offset + fan_in * out` (column-major `out × fan_in`), then the
/// bias `out` entries long.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct LayerSpan {
    pub offset: usize,
    pub fan_in: usize,
    pub out: usize,
}

impl LayerSpan {
    /// Range of the weights in the parameter vector.
    pub fn weights(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.fan_in * self.out
    }

    /// Range of the biases in the parameter vector.
    pub fn biases(&self) -> std::ops::Range<usize> {
        let end = self.offset + self.fan_in * self.out;
        end..end + self.out
    }
}

/// The offset of each layer's weight block for layer widths `sizes`
/// (`[in, hidden..., out]`), and the total number of parameters.
pub(crate) fn layer_layout(sizes: &[usize]) -> (Vec<usize>, usize) {
    let mut offsets = Vec::with_capacity(sizes.len().saturating_sub(1));
    let mut n = 0;
    for w in sizes.windows(2) {
        offsets.push(n);
        n += w[0] * w[1] + w[1];
    }
    (offsets, n)
}

/// Each layer's span for layer widths `sizes`.
pub(crate) fn layer_spans(sizes: &[usize]) -> Vec<LayerSpan> {
    let (offsets, _) = layer_layout(sizes);
    offsets
        .iter()
        .zip(sizes.windows(2))
        .map(|(&offset, w)| LayerSpan {
            offset,
            fan_in: w[0],
            out: w[1],
        })
        .collect()
}
