"""Writes tests/fixtures/ort_*.f32: Python onnxruntime's output for the shipped FP32 and INT8
models on tests/fixtures/sample.png (RGB / 255, NCHW, no letterbox needed at 256x256), as raw
little-endian float32, with the shapes in ort_outputs.json. The Rust test runs the same input.

`make_ort_fixture.py OUT_DIR` writes them to OUT_DIR instead: tests/ort_matches_python.rs does so
for the INT8 model, whose integer kernels differ between CPUs (the committed INT8 output, made on an
AVX-512 Xeon, is 19 px off on an AVX2-only EPYC, where Python onnxruntime agrees with the Rust
detector), so its reference must come from the machine the test runs on."""
import json
import os
import sys

import numpy as np
import onnxruntime as ort
from PIL import Image

here = os.path.dirname(os.path.abspath(__file__))
fixtures = os.path.join(here, "..", "tests", "fixtures")
out_dir = sys.argv[1] if len(sys.argv) > 1 else fixtures
models = os.path.join(here, "..", "models")
img = np.asarray(Image.open(os.path.join(fixtures, "sample.png")).convert("RGB"), dtype=np.float32) / 255.0
x = img.transpose(2, 0, 1)[None].copy()
meta = {"onnxruntime": ort.__version__, "input": "sample.png", "outputs": {}}
for name in ["kestrelnet-256.onnx", "kestrelnet-256-int8.onnx"]:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(os.path.join(models, name), opts, providers=["CPUExecutionProvider"])
    y = sess.run(None, {sess.get_inputs()[0].name: x})[0].astype("<f4")
    out = "ort_" + name.replace(".onnx", ".f32")
    y.tofile(os.path.join(out_dir, out))
    meta["outputs"][name] = {"file": out, "shape": list(y.shape)}
    print(name, y.shape, float(y[0, 4:].max()))
json.dump(meta, open(os.path.join(out_dir, "ort_outputs.json"), "w"), indent=1)
