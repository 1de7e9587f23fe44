//! The operators of the ONNX subset that [`OnnxModel`](crate::OnnxModel)
//! evaluates, in `f64`, on row-major tensors.

use std::collections::HashMap;

use crate::error::PolicyError;
use crate::onnx_model::{Node, OnnxTensor};
use crate::protobuf::malformed;

/// The result of `node` on the tensors in `env`.
///
/// # Errors
/// [`PolicyError::Format`] for an unsupported operator, a missing operand
/// or operands of incompatible shapes.
pub(crate) fn eval_node(
    node: &Node,
    env: &HashMap<&str, OnnxTensor>,
) -> Result<OnnxTensor, PolicyError> {
    let arg = |i: usize| -> Result<&OnnxTensor, PolicyError> {
        let name = node
            .inputs
            .get(i)
            .ok_or_else(|| malformed(format!("{} node: operand {i} missing", node.op)))?;
        env.get(name.as_str())
            .ok_or_else(|| malformed(format!("{} node: `{name}` is not defined", node.op)))
    };
    match node.op.as_str() {
        "Add" => broadcast(arg(0)?, arg(1)?, |a, b| a + b),
        "Sub" => broadcast(arg(0)?, arg(1)?, |a, b| a - b),
        "Mul" => broadcast(arg(0)?, arg(1)?, |a, b| a * b),
        "Relu" => Ok(map(arg(0)?, |v| if v > 0.0 { v } else { 0.0 })),
        "Tanh" => Ok(map(arg(0)?, f64::tanh)),
        "Identity" => Ok(arg(0)?.clone()),
        "MatMul" => gemm(arg(0)?, arg(1)?, None, GemmFlags::default()),
        "Gemm" => {
            let c = if node.inputs.len() > 2 {
                Some(arg(2)?)
            } else {
                None
            };
            gemm(arg(0)?, arg(1)?, c, GemmFlags::of(node))
        }
        op => Err(malformed(format!("unsupported operator `{op}`"))),
    }
}

fn map(t: &OnnxTensor, f: impl Fn(f64) -> f64) -> OnnxTensor {
    OnnxTensor {
        dims: t.dims.clone(),
        values: t.values.iter().map(|&v| f(v)).collect(),
    }
}

/// `f(a, b)` elementwise with numpy broadcasting (dimensions aligned from
/// the right; a dimension of 1 or a missing one stretches).
fn broadcast(
    a: &OnnxTensor,
    b: &OnnxTensor,
    f: impl Fn(f64, f64) -> f64,
) -> Result<OnnxTensor, PolicyError> {
    let rank = a.dims.len().max(b.dims.len());
    let padded = |d: &[usize]| {
        let mut v = vec![1; rank - d.len()];
        v.extend_from_slice(d);
        v
    };
    let (da, db) = (padded(&a.dims), padded(&b.dims));
    let mut dims = Vec::with_capacity(rank);
    for (&x, &y) in da.iter().zip(&db) {
        if x != y && x != 1 && y != 1 {
            return Err(malformed(format!(
                "shapes {:?} and {:?} do not broadcast",
                a.dims, b.dims
            )));
        }
        dims.push(x.max(y));
    }
    // Row-major strides, zero along stretched dimensions.
    let strides = |d: &[usize]| {
        let mut s = vec![0; rank];
        let mut acc = 1;
        for k in (0..rank).rev() {
            s[k] = if d[k] == 1 { 0 } else { acc };
            acc *= d[k];
        }
        s
    };
    let (sa, sb) = (strides(&da), strides(&db));
    let count: usize = dims.iter().product();
    let mut values = Vec::with_capacity(count);
    let mut index = vec![0; rank];
    for _ in 0..count {
        let ia: usize = index.iter().zip(&sa).map(|(i, s)| i * s).sum();
        let ib: usize = index.iter().zip(&sb).map(|(i, s)| i * s).sum();
        values.push(f(a.values[ia], b.values[ib]));
        for k in (0..rank).rev() {
            index[k] += 1;
            if index[k] < dims[k] {
                break;
            }
            index[k] = 0;
        }
    }
    Ok(OnnxTensor { dims, values })
}

/// The attributes of `Gemm`: `Y = alpha · A' B' + beta · C`.
#[derive(Debug, Clone, Copy)]
struct GemmFlags {
    trans_a: bool,
    trans_b: bool,
    alpha: f64,
    beta: f64,
}

impl Default for GemmFlags {
    fn default() -> Self {
        Self {
            trans_a: false,
            trans_b: false,
            alpha: 1.0,
            beta: 1.0,
        }
    }
}

impl GemmFlags {
    fn of(node: &Node) -> Self {
        let int = |n: &str| node.ints.iter().find(|(k, _)| k == n).map(|(_, v)| *v);
        let float = |n: &str| node.floats.iter().find(|(k, _)| k == n).map(|(_, v)| *v);
        Self {
            trans_a: int("transA") == Some(1),
            trans_b: int("transB") == Some(1),
            alpha: float("alpha").map_or(1.0, f64::from),
            beta: float("beta").map_or(1.0, f64::from),
        }
    }
}

/// `alpha · op(A) op(B) (+ beta · C, broadcast)` for matrices `A`, `B`.
fn gemm(
    a: &OnnxTensor,
    b: &OnnxTensor,
    c: Option<&OnnxTensor>,
    flags: GemmFlags,
) -> Result<OnnxTensor, PolicyError> {
    let (&[ra, ca], &[rb, cb]) = (a.dims.as_slice(), b.dims.as_slice()) else {
        return Err(malformed(
            "Gemm/MatMul of tensors that are not matrices".into(),
        ));
    };
    let (m, k) = if flags.trans_a { (ca, ra) } else { (ra, ca) };
    let (k2, n) = if flags.trans_b { (cb, rb) } else { (rb, cb) };
    if k != k2 {
        return Err(malformed(format!(
            "Gemm/MatMul of {:?} and {:?}: inner dimensions differ",
            a.dims, b.dims
        )));
    }
    let at = |i: usize, p: usize| {
        if flags.trans_a {
            a.values[p * ca + i]
        } else {
            a.values[i * ca + p]
        }
    };
    let bt = |p: usize, j: usize| {
        if flags.trans_b {
            b.values[j * cb + p]
        } else {
            b.values[p * cb + j]
        }
    };
    let mut values = Vec::with_capacity(m * n);
    for i in 0..m {
        for j in 0..n {
            let dot: f64 = (0..k).map(|p| at(i, p) * bt(p, j)).sum();
            values.push(flags.alpha * dot);
        }
    }
    let product = OnnxTensor {
        dims: vec![m, n],
        values,
    };
    match c {
        None => Ok(product),
        Some(c) => broadcast(&product, c, |p, cv| p + flags.beta * cv),
    }
}
