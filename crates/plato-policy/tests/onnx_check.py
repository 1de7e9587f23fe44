#!/usr/bin/env python3
"""Loads the ONNX models that plato-policy's test `onnx::writes_the_reference_for_the_onnxruntime_check`
writes (`cargo test -p plato-policy --test lib onnx`) with onnx and onnxruntime, checks them
with onnx.checker, runs them on the test's observations and compares the outputs with the
actions of `Policy::act` written next to them.

Usage: python3 crates/plato-policy/tests/onnx_check.py [DIR]
(DIR defaults to target/tmp/onnx_check of this workspace). Needs `pip install onnx onnxruntime`.
Exits 1 if a mean differs from `act` by more than the tolerance of its precision.
"""
import json
import pathlib
import sys

import numpy as np
import onnx
import onnxruntime as ort

ROOT = pathlib.Path(__file__).resolve().parents[3]
DIR = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "target" / "tmp" / "onnx_check"

ref = json.loads((DIR / "reference.json").read_text())
obs = np.array(ref["observations"], dtype=np.float64)
means = np.array(ref["means"], dtype=np.float64)
cov = np.array(ref["covariance"], dtype=np.float64)

failed = False
# (file, input dtype, tolerance on |mean - act| relative to max(1, |act|))
for name, dtype, tol in [("model.onnx", np.float64, 1e-6), ("model_f32.onnx", np.float32, 1e-5)]:
    model = onnx.load(str(DIR / name))
    onnx.checker.check_model(model, full_check=True)
    meta = {p.key: p.value for p in model.metadata_props}
    session = ort.InferenceSession(str(DIR / name), providers=["CPUExecutionProvider"])
    mean, covariance = session.run(["mean", "covariance"], {"observation": obs.astype(dtype)})
    err = np.max(np.abs(mean.astype(np.float64) - means) / np.maximum(1.0, np.abs(means)))
    cov_err = np.max(np.abs(covariance.astype(np.float64) - cov) / np.maximum(1.0, np.abs(cov)))
    meta_cov = np.array(json.loads(meta["plato.covariance"])).reshape(cov.shape)
    ok = err <= tol and cov_err <= tol and np.array_equal(meta_cov, cov)
    failed |= not ok
    print(
        f"{name}: opset {model.opset_import[0].version}, {len(obs)} observations, "
        f"max relative |mean - act| = {err:.3e}, covariance {cov_err:.3e} "
        f"(tolerance {tol:g}): {'ok' if ok else 'FAILED'}"
    )
sys.exit(1 if failed else 0)
