"""Export a trained KestrelNet checkpoint to ONNX (YOLOv8 output layout), with the metadata the
Rust detector reads: names, imgsz, stride, task."""
import argparse

import onnx
import torch

import model as model_module
from model import NAMES, KestrelNet, parameters


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--layout", choices=["v8", "v5"], default="v8", help="v5: [1, N, 5 + nc] with objectness 1, to test decoders")
    args = ap.parse_args()
    ckpt = torch.load(args.weights, map_location="cpu")
    model_module.ACTIVATION["act"] = ckpt.get("args", {}).get("act", "silu")
    model = KestrelNet()
    model.load_state_dict(ckpt["model"])
    model.eval()
    model.export = True
    x = torch.zeros(1, 3, args.size, args.size)
    net = model
    if args.layout == "v5":
        class V5(torch.nn.Module):
            def __init__(self, m):
                super().__init__()
                self.m = m

            def forward(self, x):
                y = self.m(x).transpose(1, 2)  # [1, N, 4 + nc]
                return torch.cat([y[..., :4], torch.ones_like(y[..., :1]), y[..., 4:]], -1)

        net = V5(model)
    torch.onnx.export(net, x, args.out, input_names=["images"], output_names=["output0"], opset_version=17, dynamo=False)
    m = onnx.load(args.out)
    meta = {
        "names": "{" + ", ".join(f"{i}: '{n}'" for i, n in enumerate(NAMES)) + "}",
        "imgsz": f"[{args.size}, {args.size}]",
        "stride": "32",
        "task": "detect",
        "format": "yolov8" if args.layout == "v8" else "yolov5",
        "parameters": str(parameters(model)),
        "author": "Kestrel (screener/train)",
        "epoch": str(ckpt.get("epoch")),
        "activation": model_module.ACTIVATION["act"],
    }
    del m.metadata_props[:]
    for k, v in meta.items():
        m.metadata_props.add(key=k, value=v)
    onnx.checker.check_model(m)
    onnx.save(m, args.out)
    print("wrote", args.out, "parameters", parameters(model))


if __name__ == "__main__":
    main()
