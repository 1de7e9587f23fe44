//! A reader and evaluator of the ONNX subset that [`GaussianMlp::to_onnx`]
//! writes: the model's graph (inputs, outputs, initializers of `float` or
//! `double`, nodes `Sub`, `Add`, `Mul` with numpy broadcasting, `Gemm`,
//! `MatMul`, `Relu`, `Tanh`, `Identity`) and its `metadata_props`,
//! evaluated in `f64`. It checks exported files without an ONNX runtime.
//!
//! [`GaussianMlp::to_onnx`]: crate::GaussianMlp::to_onnx

use std::collections::HashMap;
use std::path::Path;

use crate::error::PolicyError;
use crate::onnx_eval::{entry_count, eval_node};
use crate::onnx_graph::{Node, OnnxTensor, OnnxValueInfo};
use crate::protobuf::{Reader, Value, malformed};

/// An ONNX model parsed from its protocol-buffers encoding (the subset
/// described in the module docs), ready to evaluate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OnnxModel {
    ir_version: i64,
    opset: i64,
    inputs: Vec<OnnxValueInfo>,
    outputs: Vec<OnnxValueInfo>,
    initializers: Vec<(String, OnnxTensor)>,
    nodes: Vec<Node>,
    metadata: Vec<(String, String)>,
}

impl OnnxModel {
    /// Parses a `ModelProto`.
    ///
    /// # Errors
    /// [`PolicyError::Format`] naming what is malformed or unsupported.
    pub fn parse(bytes: &[u8]) -> Result<Self, PolicyError> {
        let mut model = OnnxModel::default();
        let mut r = Reader::new(bytes);
        while let Some((field, v)) = r.next_field()? {
            match field {
                1 => model.ir_version = v.int("ModelProto.ir_version")?,
                7 => model.parse_graph(v.bytes("ModelProto.graph")?)?,
                8 => {
                    let mut o = Reader::new(v.bytes("ModelProto.opset_import")?);
                    while let Some((f, v)) = o.next_field()? {
                        if f == 2 {
                            model.opset = v.int("OperatorSetIdProto.version")?;
                        }
                    }
                }
                14 => {
                    let (mut key, mut value) = (String::new(), String::new());
                    let mut e = Reader::new(v.bytes("ModelProto.metadata_props")?);
                    while let Some((f, v)) = e.next_field()? {
                        match f {
                            1 => key = v.string("StringStringEntryProto.key")?,
                            2 => value = v.string("StringStringEntryProto.value")?,
                            _ => {}
                        }
                    }
                    model.metadata.push((key, value));
                }
                _ => {}
            }
        }
        Ok(model)
    }

    /// Reads and parses the model file at `path`.
    ///
    /// # Errors
    /// [`PolicyError::Io`], or as [`parse`](Self::parse).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PolicyError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| PolicyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&bytes)
    }

    fn parse_graph(&mut self, bytes: &[u8]) -> Result<(), PolicyError> {
        let mut r = Reader::new(bytes);
        while let Some((field, v)) = r.next_field()? {
            match field {
                1 => self.nodes.push(parse_node(v.bytes("GraphProto.node")?)?),
                5 => self
                    .initializers
                    .push(parse_tensor(v.bytes("GraphProto.initializer")?)?),
                11 => self
                    .inputs
                    .push(parse_value_info(v.bytes("GraphProto.input")?)?),
                12 => self
                    .outputs
                    .push(parse_value_info(v.bytes("GraphProto.output")?)?),
                _ => {}
            }
        }
        Ok(())
    }

    /// The IR version and the default-domain opset the model declares.
    pub fn versions(&self) -> (i64, i64) {
        (self.ir_version, self.opset)
    }

    /// The graph's inputs.
    pub fn inputs(&self) -> &[OnnxValueInfo] {
        &self.inputs
    }

    /// The graph's outputs.
    pub fn outputs(&self) -> &[OnnxValueInfo] {
        &self.outputs
    }

    /// The `metadata_props` (key, value), in file order.
    pub fn metadata(&self) -> &[(String, String)] {
        &self.metadata
    }

    /// The value of metadata key `key`, if present.
    pub fn metadata_value(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Evaluates the graph with `input` as its (only) input and returns its
    /// outputs in graph order.
    ///
    /// # Errors
    /// [`PolicyError::Format`] if the graph has not exactly one input, a
    /// node has an unsupported operator or missing operands, or shapes do
    /// not match; [`PolicyError::DimensionMismatch`] if `input` does not
    /// fit the declared input.
    pub fn run(&self, input: &OnnxTensor) -> Result<Vec<OnnxTensor>, PolicyError> {
        let [declared] = self.inputs.as_slice() else {
            return Err(malformed(format!(
                "{} graph inputs, expected 1",
                self.inputs.len()
            )));
        };
        check_input(declared, input)?;
        let mut env: HashMap<&str, OnnxTensor> = HashMap::new();
        for (name, t) in &self.initializers {
            env.insert(name, t.clone());
        }
        env.insert(&declared.name, input.clone());
        for node in &self.nodes {
            let out = eval_node(node, &env)?;
            let name = node
                .outputs
                .first()
                .ok_or_else(|| malformed(format!("{} node without output", node.op)))?;
            env.insert(name, out);
        }
        self.outputs
            .iter()
            .map(|o| {
                env.get(o.name.as_str())
                    .cloned()
                    .ok_or_else(|| malformed(format!("output `{}` is not computed", o.name)))
            })
            .collect()
    }
}

/// `input` against the declared dimensions (symbolic ones match any size).
fn check_input(declared: &OnnxValueInfo, input: &OnnxTensor) -> Result<(), PolicyError> {
    let mismatch = |what, expected, found| PolicyError::DimensionMismatch {
        what,
        expected,
        found,
    };
    if input.dims.len() != declared.dims.len() {
        let (e, f) = (declared.dims.len(), input.dims.len());
        return Err(mismatch("ONNX input rank (number of dimensions)", e, f));
    }
    for (&n, d) in input.dims.iter().zip(&declared.dims) {
        if let Some(d) = *d
            && d != n
        {
            return Err(mismatch(
                "ONNX input dimension (e.g. observation_dim)",
                d,
                n,
            ));
        }
    }
    let count = entry_count(&input.dims, "ONNX input")?;
    if count != input.values.len() {
        let found = input.values.len();
        return Err(mismatch(
            "ONNX input entries (product of its dims)",
            count,
            found,
        ));
    }
    Ok(())
}

fn parse_node(bytes: &[u8]) -> Result<Node, PolicyError> {
    let mut node = Node {
        op: String::new(),
        inputs: Vec::new(),
        outputs: Vec::new(),
        ints: Vec::new(),
        floats: Vec::new(),
    };
    let mut r = Reader::new(bytes);
    while let Some((field, v)) = r.next_field()? {
        match field {
            1 => node.inputs.push(v.string("NodeProto.input")?),
            2 => node.outputs.push(v.string("NodeProto.output")?),
            4 => node.op = v.string("NodeProto.op_type")?,
            5 => parse_attribute(v.bytes("NodeProto.attribute")?, &mut node)?,
            7 => {
                let domain = v.string("NodeProto.domain")?;
                if !domain.is_empty() && domain != "ai.onnx" {
                    return Err(malformed(format!("operator domain `{domain}`")));
                }
            }
            _ => {}
        }
    }
    Ok(node)
}

fn parse_attribute(bytes: &[u8], node: &mut Node) -> Result<(), PolicyError> {
    let mut name = String::new();
    let (mut int, mut float) = (None, None);
    let mut r = Reader::new(bytes);
    while let Some((field, v)) = r.next_field()? {
        match field {
            1 => name = v.string("AttributeProto.name")?,
            2 => float = Some(v.float("AttributeProto.f")?),
            3 => int = Some(v.int("AttributeProto.i")?),
            _ => {}
        }
    }
    if let Some(i) = int {
        node.ints.push((name.clone(), i));
    }
    if let Some(f) = float {
        node.floats.push((name, f));
    }
    Ok(())
}

fn parse_value_info(bytes: &[u8]) -> Result<OnnxValueInfo, PolicyError> {
    let mut info = OnnxValueInfo {
        name: String::new(),
        dims: Vec::new(),
    };
    let mut r = Reader::new(bytes);
    while let Some((field, v)) = r.next_field()? {
        match field {
            1 => info.name = v.string("ValueInfoProto.name")?,
            2 => info.dims = parse_shape(v.bytes("ValueInfoProto.type")?)?,
            _ => {}
        }
    }
    Ok(info)
}

/// The dimensions in a `TypeProto` (`tensor_type.shape.dim`).
fn parse_shape(type_proto: &[u8]) -> Result<Vec<Option<usize>>, PolicyError> {
    let mut dims = Vec::new();
    let mut t = Reader::new(type_proto);
    while let Some((1, v)) = t.next_field()? {
        let mut tt = Reader::new(v.bytes("TypeProto.tensor_type")?);
        while let Some((f, v)) = tt.next_field()? {
            if f != 2 {
                continue;
            }
            let mut shape = Reader::new(v.bytes("TypeProto.Tensor.shape")?);
            while let Some((1, v)) = shape.next_field()? {
                let mut dim = Reader::new(v.bytes("TensorShapeProto.dim")?);
                let mut value = None;
                while let Some((f, v)) = dim.next_field()? {
                    if f == 1 {
                        let n = v.int("Dimension.dim_value")?;
                        value = usize::try_from(n).ok();
                    }
                }
                dims.push(value);
            }
        }
    }
    Ok(dims)
}

/// A `TensorProto` of `float` or `double` (raw or typed data), and its name.
fn parse_tensor(bytes: &[u8]) -> Result<(String, OnnxTensor), PolicyError> {
    let (mut name, mut data_type) = (String::new(), 0);
    let mut dims = Vec::new();
    let (mut raw, mut typed) = (None, Vec::new());
    let mut r = Reader::new(bytes);
    while let Some((field, v)) = r.next_field()? {
        match field {
            1 => Reader::ints(v, &mut dims, "TensorProto.dims")?,
            2 => data_type = v.int("TensorProto.data_type")?,
            4 => typed.extend(floats(v)?),
            8 => name = v.string("TensorProto.name")?,
            9 => raw = Some(v.bytes("TensorProto.raw_data")?),
            10 => typed.extend(doubles(v)?),
            _ => {}
        }
    }
    let dims = dims
        .iter()
        .map(|&d| usize::try_from(d).map_err(|_| malformed(format!("tensor `{name}`: dims"))))
        .collect::<Result<Vec<usize>, _>>()?;
    let width = match data_type {
        1 => 4,
        11 => 8,
        t => return Err(malformed(format!("tensor `{name}`: data type {t}"))),
    };
    if raw.is_some_and(|b| b.len() % width != 0) {
        return Err(malformed(format!(
            "tensor `{name}`: raw_data is not a whole number of values"
        )));
    }
    let values = match raw {
        Some(b) if width == 4 => b
            .chunks_exact(4)
            .map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect(),
        Some(b) => b
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(std::array::from_fn(|i| c[i])))
            .collect(),
        None => typed,
    };
    let count = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    if count != Some(values.len()) {
        return Err(malformed(format!(
            "tensor `{name}`: {} values for dims {dims:?}",
            values.len()
        )));
    }
    Ok((name, OnnxTensor { dims, values }))
}

/// The floats of a `float_data` field (packed, or one unpacked value).
fn floats(v: Value<'_>) -> Result<Vec<f64>, PolicyError> {
    match v {
        Value::Fixed32(b) => Ok(vec![f64::from(f32::from_bits(b))]),
        Value::Bytes(b) => Ok(b
            .chunks_exact(4)
            .map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect()),
        _ => Err(malformed("TensorProto.float_data".into())),
    }
}

/// The doubles of a `double_data` field (packed, or one unpacked value).
fn doubles(v: Value<'_>) -> Result<Vec<f64>, PolicyError> {
    match v {
        Value::Fixed64(b) => Ok(vec![f64::from_bits(b)]),
        Value::Bytes(b) => Ok(b
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(std::array::from_fn(|i| c[i])))
            .collect()),
        _ => Err(malformed("TensorProto.double_data".into())),
    }
}
