//! The operators of the ONNX subset that [`OnnxModel`](crate::OnnxModel)
//! evaluates, in `f64`, on row-major tensors.

use std::collections::HashMap;

use crate::error::PolicyError;
use crate::onnx_graph::{Node, OnnxTensor};
use crate::protobuf::malformed;

/// The most entries a tensor computed by the evaluator may have (2²⁵,
/// 256 MiB of `f64`): a larger result, which a crafted file could ask for
/// (e.g. the product of two empty-looking matrices of huge outer
/// dimensions), is a [`PolicyError::Format`] instead of an allocation
/// failure.
pub const MAX_TENSOR_ENTRIES: usize = 1 << 25;

/// The number of entries of a tensor of dimensions `dims`, or an error if
/// it overflows or exceeds [`MAX_TENSOR_ENTRIES`].
pub(crate) fn entry_count(dims: &[usize], what: &str) -> Result<usize, PolicyError> {
    dims.iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .filter(|&n| n <= MAX_TENSOR_ENTRIES)
        .ok_or_else(|| {
            malformed(format!(
                "{what}: dimensions {dims:?} exceed {MAX_TENSOR_ENTRIES} entries"
            ))
        })
}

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
        // A dimension of 1 takes the other's size (including 0).
        dims.push(if x == 1 { y } else { x });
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
    let count = entry_count(&dims, "broadcast result")?;
    if count == 0 {
        return Ok(OnnxTensor {
            dims,
            values: Vec::new(),
        });
    }
    // Every dimension is now at most `count`, so the strides cannot overflow.
    let (sa, sb) = (strides(&da), strides(&db));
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
    let mut values = Vec::with_capacity(entry_count(&[m, n], "Gemm/MatMul result")?);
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
    let Some(c) = c else {
        return Ok(product);
    };
    let sum = broadcast(&product, c, |p, cv| p + flags.beta * cv)?;
    if sum.dims != product.dims {
        return Err(malformed(format!(
            "Gemm: C of dimensions {:?} does not broadcast to {:?}",
            c.dims, product.dims
        )));
    }
    Ok(sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tensor(dims: &[usize], values: &[f64]) -> OnnxTensor {
        OnnxTensor {
            dims: dims.to_vec(),
            values: values.to_vec(),
        }
    }

    #[test]
    fn broadcasting_follows_numpy() {
        let a = tensor(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let row = tensor(&[3], &[10.0, 20.0, 30.0]);
        let col = tensor(&[2, 1], &[100.0, 200.0]);
        let sum = broadcast(&a, &row, |x, y| x + y).unwrap();
        assert_eq!(sum.values, [11.0, 22.0, 33.0, 14.0, 25.0, 36.0]);
        let prod = broadcast(&col, &row, |x, y| x * y).unwrap();
        assert_eq!(prod.dims, [2, 3]);
        assert_eq!(prod.values, [1e3, 2e3, 3e3, 2e3, 4e3, 6e3]);
        // A dimension of 1 stretches to 0, not the other way round.
        let empty = broadcast(&tensor(&[1], &[1.0]), &tensor(&[0], &[]), |x, y| x + y).unwrap();
        assert_eq!(empty.dims, [0]);
        assert!(broadcast(&a, &tensor(&[2], &[1.0, 2.0]), |x, y| x + y).is_err());
    }

    #[test]
    fn gemm_honours_its_attributes() {
        let a = tensor(&[2, 2], &[1.0, 2.0, 3.0, 4.0]);
        let b = tensor(&[2, 2], &[5.0, 6.0, 7.0, 8.0]);
        let c = tensor(&[2], &[1.0, -1.0]);
        let flags = GemmFlags {
            trans_a: true,
            trans_b: true,
            alpha: 2.0,
            beta: 3.0,
        };
        // Aᵀ Bᵀ = [[1·5+3·6, 1·7+3·8], [2·5+4·6, 2·7+4·8]] = [[23, 31], [34, 46]].
        let y = gemm(&a, &b, Some(&c), flags).unwrap();
        assert_eq!(y.values, [49.0, 59.0, 71.0, 89.0]);
        let plain = gemm(&a, &b, None, GemmFlags::default()).unwrap();
        assert_eq!(plain.values, [19.0, 22.0, 43.0, 50.0]);
        // C may not widen the product.
        let wide = tensor(&[2, 2, 1], &[0.0; 4]);
        assert!(gemm(&a, &b, Some(&wide), GemmFlags::default()).is_err());
        assert!(gemm(&a, &tensor(&[3, 1], &[0.0; 3]), None, GemmFlags::default()).is_err());
    }

    #[test]
    fn results_too_large_are_errors_not_allocations() {
        // Two empty matrices whose product would have 2⁴⁰ entries.
        let a = tensor(&[1 << 20, 0], &[]);
        let b = tensor(&[0, 1 << 20], &[]);
        assert!(gemm(&a, &b, None, GemmFlags::default()).is_err());
        let col = tensor(&[1 << 13, 1], &vec![0.0; 1 << 13]);
        let row = tensor(&[1 << 13], &vec![0.0; 1 << 13]);
        assert!(broadcast(&col, &row, |x, y| x + y).is_err());
        assert!(entry_count(&[usize::MAX, 2], "x").is_err());
        assert_eq!(entry_count(&[3, 0, usize::MAX], "x").unwrap(), 0);
    }
}
