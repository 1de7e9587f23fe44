//! Export of a [`GaussianMlp`] as an ONNX model (opset 13), encoded here
//! (the ONNX protocol-buffers messages `ModelProto`, `GraphProto`,
//! `NodeProto`, `AttributeProto`, `TensorProto`, `ValueInfoProto`; no
//! protobuf dependency).
//!
//! The graph takes `observation` (`batch × observation_dim`, raw units)
//! and computes exactly the function of [`act`](crate::Policy::act):
//! `x₀ = (observation − input_mean) · input_inv_std` (`Sub`, `Mul`), one
//! `Gemm` per layer (`x Wᵀ + b`, `transB = 1`) with `Relu` or `Tanh` after
//! the hidden ones, and `mean = ŷ · output_std + output_mean` (`Mul`,
//! `Add`), the output `mean` (`batch × NU`, raw control units, e.g.
//! rad/s). The constant covariance `Σ_θ` ((rad/s)²) is the second output
//! `covariance` (`NU × NU`, an `Identity` of an initializer) and is also
//! in the model's `metadata_props` (`plato.covariance`, JSON, row-major),
//! with the action and observation dimensions, the hidden widths, the
//! activation and the element type.
//!
//! Why opset 13 and IR version 7: every operator used has had `double`
//! support and its present semantics since opset 13 (ONNX 1.8, whose IR
//! version is 7), so any runtime of the last years (onnxruntime 1.6 and
//! later) loads the files, and nothing newer is needed.

use std::path::Path;

use crate::config::Activation;
use crate::error::PolicyError;
use crate::io::FORMAT_NAME;
use crate::mlp::GaussianMlp;
use crate::protobuf::Writer;

/// The ONNX opset the exported models use.
pub const ONNX_OPSET: i64 = 13;
/// The ONNX IR version written (the one of opset 13, ONNX 1.8).
pub const ONNX_IR_VERSION: i64 = 7;

/// Element type of the tensors of an exported model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OnnxPrecision {
    /// `double` everywhere: the exported means agree with
    /// [`act`](crate::Policy::act) to rounding (about 1e-13 relative).
    #[default]
    F64,
    /// `float` everywhere (parameters rounded to `f32`; evaluated in `f32`
    /// the means agree to about 1e-7 relative, at most 2e-6 measured on
    /// paper-scale policies, e.g. 7e-4 rad/s at 440 rad/s), for runtimes or
    /// accelerators without `double`.
    F32,
}

impl OnnxPrecision {
    /// The ONNX `TensorProto.DataType` code (`FLOAT` = 1, `DOUBLE` = 11).
    pub(crate) fn code(self) -> i64 {
        match self {
            OnnxPrecision::F64 => 11,
            OnnxPrecision::F32 => 1,
        }
    }
}

/// A graph being built: its nodes and initializers, encoded as they come.
struct Graph {
    nodes: Vec<Vec<u8>>,
    initializers: Vec<Vec<u8>>,
    precision: OnnxPrecision,
}

impl Graph {
    /// A constant tensor `name` of shape `dims` with row-major `values`.
    fn initializer(&mut self, name: &str, dims: &[usize], values: impl Iterator<Item = f64>) {
        let mut w = Writer::default();
        for &d in dims {
            w.int(1, d as i64); // dims
        }
        w.int(2, self.precision.code()); // data_type
        w.string(8, name); // name
        let mut raw = Vec::new();
        for v in values {
            match self.precision {
                OnnxPrecision::F64 => raw.extend_from_slice(&v.to_le_bytes()),
                OnnxPrecision::F32 => raw.extend_from_slice(&(v as f32).to_le_bytes()),
            }
        }
        w.bytes(9, &raw); // raw_data (little-endian)
        self.initializers.push(w.into_bytes());
    }

    /// A node `op(inputs) → output`, with `transB = 1` if `trans_b`.
    fn node(&mut self, op: &str, inputs: &[&str], output: &str, trans_b: bool) {
        let mut w = Writer::default();
        for i in inputs {
            w.string(1, i); // input
        }
        w.string(2, output); // output
        w.string(3, output); // name
        w.string(4, op); // op_type
        if trans_b {
            w.message(5, |a| {
                a.string(1, "transB"); // name
                a.int(3, 1); // i
                a.int(20, 2); // type = INT
            });
        }
        self.nodes.push(w.into_bytes());
    }
}

/// A `ValueInfoProto` of a tensor `name` with element type `elem` and
/// dimensions `dims` (`None`: the symbolic batch dimension).
fn value_info(w: &mut Writer, field: u32, name: &str, elem: i64, dims: &[Option<usize>]) {
    w.message(field, |v| {
        v.string(1, name); // name
        v.message(2, |t| {
            // TypeProto.tensor_type
            t.message(1, |tt| {
                tt.int(1, elem); // elem_type
                tt.message(2, |shape| {
                    for d in dims {
                        shape.message(1, |dim| match d {
                            Some(n) => dim.int(1, *n as i64), // dim_value
                            None => dim.string(2, "batch"),   // dim_param
                        });
                    }
                });
            });
        });
    });
}

impl<const NU: usize> GaussianMlp<NU> {
    /// The network as an ONNX model (IR [`ONNX_IR_VERSION`], opset
    /// [`ONNX_OPSET`]; see the [crate docs](crate#onnx-export) for loading
    /// it in Python with onnxruntime): input `observation`
    /// (`batch × observation_dim`, `batch` symbolic), outputs `mean`
    /// (`batch × NU`, the mean of [`act`](crate::Policy::act) for each row)
    /// and `covariance` (`NU × NU`, constant), all of element type
    /// `precision`. Read it back with [`OnnxModel::parse`](crate::OnnxModel::parse).
    pub fn to_onnx(&self, precision: OnnxPrecision) -> Vec<u8> {
        let mut g = Graph {
            nodes: Vec::new(),
            initializers: Vec::new(),
            precision,
        };
        let d = self.observation_dim;
        let norm = &self.norm;
        g.initializer("input_mean", &[d], norm.input_mean.iter().copied());
        g.initializer("input_inv_std", &[d], norm.input_inv_std.iter().copied());
        g.node("Sub", &["observation", "input_mean"], "centred", false);
        g.node("Mul", &["centred", "input_inv_std"], "x0", false);
        let n_layers = self.sizes.len() - 1;
        for l in 0..n_layers {
            let (fan_in, out) = (self.sizes[l], self.sizes[l + 1]);
            let off = self.offsets[l];
            let w = &self.params[off..off + fan_in * out];
            let b = &self.params[off + fan_in * out..off + fan_in * out + out];
            let (wn, bn) = (format!("W{l}"), format!("b{l}"));
            // ONNX is row-major: row i of the `out × fan_in` matrix.
            let rows = (0..out).flat_map(|i| (0..fan_in).map(move |j| w[i + j * out]));
            g.initializer(&wn, &[out, fan_in], rows);
            g.initializer(&bn, &[out], b.iter().copied());
            let x = format!("x{l}");
            let last = l + 1 == n_layers;
            let z = if last {
                "y".to_string()
            } else {
                format!("z{}", l + 1)
            };
            g.node("Gemm", &[&x, &wn, &bn], &z, true);
            if !last {
                let op = match self.config.activation {
                    Activation::Relu => "Relu",
                    Activation::Tanh => "Tanh",
                };
                g.node(op, &[&z], &format!("x{}", l + 1), false);
            }
        }
        g.initializer("output_std", &[NU], norm.output_std.iter().copied());
        g.initializer("output_mean", &[NU], norm.output_mean.iter().copied());
        g.node("Mul", &["y", "output_std"], "scaled", false);
        g.node("Add", &["scaled", "output_mean"], "mean", false);
        let cov = self.covariance;
        let cov_rows = (0..NU).flat_map(move |i| (0..NU).map(move |j| cov[(i, j)]));
        g.initializer("covariance_value", &[NU, NU], cov_rows);
        g.node("Identity", &["covariance_value"], "covariance", false);
        self.encode_model(g)
    }

    /// The `ModelProto` around the graph `g`.
    fn encode_model(&self, g: Graph) -> Vec<u8> {
        let elem = g.precision.code();
        let mut m = Writer::default();
        m.int(1, ONNX_IR_VERSION); // ir_version
        m.string(2, "plato-policy"); // producer_name
        m.string(3, env!("CARGO_PKG_VERSION")); // producer_version
        m.message(7, |gr| {
            for n in &g.nodes {
                gr.bytes(1, n); // node
            }
            gr.string(2, "gaussian_mlp"); // name
            for t in &g.initializers {
                gr.bytes(5, t); // initializer
            }
            value_info(
                gr,
                11,
                "observation",
                elem,
                &[None, Some(self.observation_dim)],
            );
            value_info(gr, 12, "mean", elem, &[None, Some(NU)]);
            value_info(gr, 12, "covariance", elem, &[Some(NU), Some(NU)]);
        });
        m.message(8, |o| o.int(2, ONNX_OPSET)); // opset_import (default domain)
        for (key, value) in self.onnx_metadata(g.precision) {
            m.message(14, |e| {
                e.string(1, key);
                e.string(2, &value);
            });
        }
        m.into_bytes()
    }

    /// The `metadata_props` of an exported model.
    fn onnx_metadata(&self, precision: OnnxPrecision) -> Vec<(&'static str, String)> {
        let cov: Vec<f64> = (0..NU)
            .flat_map(|i| (0..NU).map(move |j| (i, j)))
            .map(|(i, j)| self.covariance[(i, j)])
            .collect();
        let activation = match self.config.activation {
            Activation::Relu => "relu",
            Activation::Tanh => "tanh",
        };
        let element_type = match precision {
            OnnxPrecision::F64 => "double",
            OnnxPrecision::F32 => "float",
        };
        vec![
            ("plato.format", FORMAT_NAME.to_string()),
            ("plato.element_type", element_type.to_string()),
            ("plato.action_dim", NU.to_string()),
            ("plato.observation_dim", self.observation_dim.to_string()),
            ("plato.hidden", format!("{:?}", self.config.hidden)),
            ("plato.activation", activation.to_string()),
            (
                "plato.covariance",
                serde_json::to_string(&cov).unwrap_or_default(),
            ),
        ]
    }

    /// Writes [`to_onnx`](Self::to_onnx) to `path` (created or truncated).
    ///
    /// # Errors
    /// [`PolicyError::Io`].
    pub fn save_onnx(
        &self,
        path: impl AsRef<Path>,
        precision: OnnxPrecision,
    ) -> Result<(), PolicyError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_onnx(precision)).map_err(|source| PolicyError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}
