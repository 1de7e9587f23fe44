#!/usr/bin/env python3
"""Independent check of plato-policy's ONNX export with onnx and onnxruntime.

Every `NAME.reference.json` in DIR names an exported model (`model`, beside it), its
element type, a batch of observations and the means and covariance that
`Policy::act` returned for them. For each, this script validates the model with
`onnx.checker` (full check, with shape inference), runs it with onnxruntime's CPU
provider, and compares:

* `double` models: max |mean - act| <= 1e-6 (rad/s), covariance likewise;
* `float` models: max |mean - act| / max(1, |act|) <= 1e-5 (the parameters and the
  arithmetic are f32);
* the `plato.covariance` metadata equals the reference covariance exactly.

The references come from the Rust test `onnx_files::writes_the_references_for_the_onnxruntime_check`
(`cargo test -p plato-policy --test lib onnx_files`, into target/tmp/onnx_check) or from
`cargo run --release --example export_onnx -- RUN_DIR OUT_DIR --reference`.

Usage: python3 crates/plato-policy/tests/onnx_check.py [DIR]
(DIR defaults to target/tmp/onnx_check of this workspace). Needs `pip install onnx onnxruntime numpy`.
Exits 1 if any model fails or no reference is found. Not part of CI.
"""
import json
import pathlib
import sys

import numpy as np
import onnx
import onnxruntime as ort

ROOT = pathlib.Path(__file__).resolve().parents[3]
DIR = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "target" / "tmp" / "onnx_check"
ABS_TOL = {"double": 1e-6}
REL_TOL = {"float": 1e-5}
DTYPE = {"double": np.float64, "float": np.float32}


def check(reference_path):
    """Checks one reference; returns (ok, max abs difference, max relative difference)."""
    ref = json.loads(reference_path.read_text())
    path = reference_path.parent / ref["model"]
    elem = ref["element_type"]
    obs = np.array(ref["observations"], dtype=np.float64)
    means = np.array(ref["means"], dtype=np.float64)
    cov = np.array(ref["covariance"], dtype=np.float64)

    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    meta = {p.key: p.value for p in model.metadata_props}
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    mean, covariance = session.run(["mean", "covariance"], {"observation": obs.astype(DTYPE[elem])})
    diff = np.abs(mean.astype(np.float64) - means)
    abs_err = float(diff.max())
    rel_err = float((diff / np.maximum(1.0, np.abs(means))).max())
    cov_diff = np.abs(covariance.astype(np.float64) - cov)
    cov_err = float((cov_diff / np.maximum(1.0, np.abs(cov))).max())
    meta_cov = np.array(json.loads(meta["plato.covariance"])).reshape(cov.shape)
    if elem in ABS_TOL:
        ok = abs_err <= ABS_TOL[elem] and float(cov_diff.max()) <= ABS_TOL[elem]
        tol = f"abs <= {ABS_TOL[elem]:g}"
    else:
        ok = rel_err <= REL_TOL[elem] and cov_err <= REL_TOL[elem]
        tol = f"rel <= {REL_TOL[elem]:g}"
    ok = ok and mean.shape == means.shape and np.array_equal(meta_cov, cov)
    print(
        f"{ref['model']}: {elem}, opset {model.opset_import[0].version}, ir {model.ir_version}, "
        f"{len(obs)} x {obs.shape[1]} observations: max |mean - act| = {abs_err:.3e} "
        f"(relative {rel_err:.3e}), covariance {cov_err:.3e} ({tol}): {'ok' if ok else 'FAILED'}"
    )
    return ok, abs_err, rel_err


def main():
    references = sorted(DIR.glob("*.reference.json"))
    if not references:
        print(f"no *.reference.json in {DIR}")
        return 1
    print(f"onnx {onnx.__version__}, onnxruntime {ort.__version__}, numpy {np.__version__}")
    results = {"double": [], "float": []}
    for r in references:
        ok, abs_err, rel_err = check(r)
        elem = json.loads(r.read_text())["element_type"]
        results[elem].append((ok, abs_err, rel_err))
    failed = sum(not ok for rs in results.values() for ok, _, _ in rs)
    for elem, rs in results.items():
        if rs:
            print(
                f"{elem}: {len(rs)} models, max |mean - act| = {max(a for _, a, _ in rs):.3e}, "
                f"max relative = {max(r for _, _, r in rs):.3e}"
            )
    print(f"{len(references) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
