#!/usr/bin/python3
"""Independent check of an exported ONNX policy (used by export_test.cpp).

usage: onnx_eval.py MODEL.onnx OBS.f32 ROWS COLS OUT.f32

Runs the ONNX checker (full_check, with shape inference), then evaluates
the model with OpenCV's DNN module (an ONNX runtime written independently
of freefloat) on ROWS observations of COLS floats, and writes the outputs
as raw float32, row-major. Exit status 0 on success.
"""
import sys

import cv2
import numpy as np
import onnx


def main() -> int:
    model_path, obs_path, rows, cols, out_path = sys.argv[1:6]
    model = onnx.load(model_path)
    onnx.checker.check_model(model, full_check=True)
    ops = sorted({n.op_type for n in model.graph.node})
    opset = [o.version for o in model.opset_import if o.domain in ("", "ai.onnx")]
    if opset != [13]:
        print(f"expected opset 13, got {opset}", file=sys.stderr)
        return 1
    obs = np.fromfile(obs_path, dtype=np.float32).reshape(int(rows), int(cols))
    net = cv2.dnn.readNetFromONNX(model_path)
    net.setInput(obs)
    out = net.forward()
    np.ascontiguousarray(out, dtype=np.float32).tofile(out_path)
    print(f"ok: ops {ops}, output shape {out.shape}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
