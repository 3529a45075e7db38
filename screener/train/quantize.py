"""Static INT8 quantisation with onnxruntime.quantization: QDQ, per-channel int8 weights,
activations uint8 (U8S8) or int8 (S8S8), calibrated on training images (never val)."""
import argparse
import glob
import os

import numpy as np
import onnx
from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
from onnxruntime.quantization.shape_inference import quant_pre_process
from PIL import Image


class Reader(CalibrationDataReader):
    def __init__(self, files, size):
        self.files = iter(files)
        self.size = size

    def get_next(self):
        f = next(self.files, None)
        if f is None:
            return None
        img = np.asarray(Image.open(f).convert("RGB").resize((self.size, self.size)), dtype=np.float32) / 255.0
        return {"images": img.transpose(2, 0, 1)[None]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--activations", choices=["uint8", "int8"], default="uint8")
    ap.add_argument("--calibration-images", type=int, default=300)
    ap.add_argument("--size", type=int, default=256)
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(args.data, "images", "train", "*.png")))[: args.calibration_images]
    pre = args.out + ".pre.onnx"
    quant_pre_process(args.model, pre)
    quantize_static(
        pre,
        args.out,
        Reader(files, args.size),
        quant_format=QuantFormat.QDQ,
        activation_type=QuantType.QUInt8 if args.activations == "uint8" else QuantType.QInt8,
        weight_type=QuantType.QInt8,
        per_channel=True,
    )
    os.remove(pre)
    # Keep the float model's metadata (names, imgsz) on the quantised one.
    src, dst = onnx.load(args.model), onnx.load(args.out)
    del dst.metadata_props[:]
    for p in src.metadata_props:
        dst.metadata_props.add(key=p.key, value=p.value)
    dst.metadata_props.add(key="quantization", value=f"static QDQ, weights int8 per-channel, activations {args.activations}, {len(files)} calibration images")
    onnx.save(dst, args.out)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
