#!/usr/bin/env python3
"""Python onnxruntime on the same input as our `ort` run (tests/mediapipe_onnx.rs).

    onnx_reference.py MODEL INPUT.f32 SHAPE(comma-separated) OUT.json
writes {output name: {"shape": [...], "values": [...]}} for every output."""

import json
import sys

import numpy as np
import onnxruntime as ort


def main() -> int:
    model, raw, shape, out = sys.argv[1:5]
    x = np.fromfile(raw, dtype="<f4").reshape([int(s) for s in shape.split(",")])
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    session = ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
    results = session.run(None, {session.get_inputs()[0].name: x})
    names = [o.name for o in session.get_outputs()]
    with open(out, "w") as f:
        json.dump({n: {"shape": list(r.shape), "values": r.astype(np.float64).ravel().tolist()}
                   for n, r in zip(names, results)}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
