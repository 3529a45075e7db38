"""Export a trained KestrelNet checkpoint to ONNX (YOLOv8 output layout), with the metadata the
Rust detector reads: names, imgsz, stride, task."""
import argparse

import onnx
import torch

from model import NAMES, KestrelNet, parameters


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", type=int, default=256)
    args = ap.parse_args()
    model = KestrelNet()
    ckpt = torch.load(args.weights, map_location="cpu")
    model.load_state_dict(ckpt["model"])
    model.eval()
    model.export = True
    x = torch.zeros(1, 3, args.size, args.size)
    torch.onnx.export(model, x, args.out, input_names=["images"], output_names=["output0"], opset_version=17, dynamo=False)
    m = onnx.load(args.out)
    meta = {
        "names": "{" + ", ".join(f"{i}: '{n}'" for i, n in enumerate(NAMES)) + "}",
        "imgsz": f"[{args.size}, {args.size}]",
        "stride": "32",
        "task": "detect",
        "format": "yolov8",
        "parameters": str(parameters(model)),
        "author": "Kestrel (screener/train)",
        "epoch": str(ckpt.get("epoch")),
    }
    del m.metadata_props[:]
    for k, v in meta.items():
        m.metadata_props.add(key=k, value=v)
    onnx.checker.check_model(m)
    onnx.save(m, args.out)
    print("wrote", args.out, "parameters", parameters(model))


if __name__ == "__main__":
    main()
