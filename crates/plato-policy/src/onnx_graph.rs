//! The pieces of an ONNX graph that the reader ([`OnnxModel`](crate::OnnxModel))
//! builds and the operators (`onnx_eval`) evaluate: tensors, value infos
//! and nodes.

/// A dense tensor, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct OnnxTensor {
    /// The dimensions (a matrix: `[rows, cols]`).
    pub dims: Vec<usize>,
    /// The entries, row-major (`dims` multiplied out of them).
    pub values: Vec<f64>,
}

/// A graph input or output: its name and dimensions (`None` for a
/// symbolic one such as the batch).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OnnxValueInfo {
    /// The tensor's name.
    pub name: String,
    /// Its dimensions.
    pub dims: Vec<Option<usize>>,
}

/// One node of the graph: operator, operand and result names, and its
/// integer and float attributes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Node {
    pub op: String,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    pub ints: Vec<(String, i64)>,
    pub floats: Vec<(String, f32)>,
}
