"""A YOLOv8n-class reference network for latency comparison: the YOLOv8n architecture (width
0.25, depth 0.33: Conv/C2f backbone, SPPF, PAN neck with C2f, decoupled head with DFL,
reg_max 16), written out here so no Ultralytics install is needed, exported with the same
output layout at the same input size. Weights are untrained: it is only timed."""
import argparse

import torch
import torch.nn as nn

from model import NAMES, parameters


class Conv(nn.Module):
    def __init__(self, c1, c2, k=1, s=1):
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, k // 2, bias=False)
        self.bn = nn.BatchNorm2d(c2)
        self.act = nn.SiLU()

    def forward(self, x):
        return self.act(self.bn(self.conv(x)))


class Bottleneck(nn.Module):
    def __init__(self, c, shortcut=True):
        super().__init__()
        self.cv1, self.cv2, self.add = Conv(c, c, 3), Conv(c, c, 3), shortcut

    def forward(self, x):
        y = self.cv2(self.cv1(x))
        return x + y if self.add else y


class C2f(nn.Module):
    def __init__(self, c1, c2, n=1, shortcut=False):
        super().__init__()
        self.c = c2 // 2
        self.cv1 = Conv(c1, 2 * self.c, 1)
        self.cv2 = Conv((2 + n) * self.c, c2, 1)
        self.m = nn.ModuleList(Bottleneck(self.c, shortcut) for _ in range(n))

    def forward(self, x):
        y = list(self.cv1(x).chunk(2, 1))
        y.extend(m(y[-1]) for m in self.m)
        return self.cv2(torch.cat(y, 1))


class SPPF(nn.Module):
    def __init__(self, c1, c2, k=5):
        super().__init__()
        c_ = c1 // 2
        self.cv1, self.cv2 = Conv(c1, c_, 1), Conv(c_ * 4, c2, 1)
        self.m = nn.MaxPool2d(k, 1, k // 2)

    def forward(self, x):
        x = self.cv1(x)
        y1 = self.m(x)
        y2 = self.m(y1)
        return self.cv2(torch.cat([x, y1, y2, self.m(y2)], 1))


class YOLOv8n(nn.Module):
    def __init__(self, nc=len(NAMES), reg_max=16):
        super().__init__()
        self.nc, self.reg_max = nc, reg_max
        self.b0, self.b1, self.b2 = Conv(3, 16, 3, 2), Conv(16, 32, 3, 2), C2f(32, 32, 1, True)
        self.b3, self.b4 = Conv(32, 64, 3, 2), C2f(64, 64, 2, True)
        self.b5, self.b6 = Conv(64, 128, 3, 2), C2f(128, 128, 2, True)
        self.b7, self.b8, self.b9 = Conv(128, 256, 3, 2), C2f(256, 256, 1, True), SPPF(256, 256)
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.h12, self.h15 = C2f(384, 128, 1), C2f(192, 64, 1)
        self.h16, self.h18 = Conv(64, 64, 3, 2), C2f(192, 128, 1)
        self.h19, self.h21 = Conv(128, 128, 3, 2), C2f(384, 256, 1)
        ch = (64, 128, 256)
        c2, c3 = max(16, ch[0] // 4, reg_max * 4), max(ch[0], min(nc, 100))
        self.cv2 = nn.ModuleList(nn.Sequential(Conv(x, c2, 3), Conv(c2, c2, 3), nn.Conv2d(c2, 4 * reg_max, 1)) for x in ch)
        self.cv3 = nn.ModuleList(nn.Sequential(Conv(x, c3, 3), Conv(c3, c3, 3), nn.Conv2d(c3, nc, 1)) for x in ch)
        self.dfl = nn.Conv2d(reg_max, 1, 1, bias=False).requires_grad_(False)
        self.dfl.weight.data[:] = torch.arange(reg_max, dtype=torch.float).view(1, reg_max, 1, 1)

    def forward(self, x):
        p3 = self.b4(self.b3(self.b2(self.b1(self.b0(x)))))
        p4 = self.b6(self.b5(p3))
        p5 = self.b9(self.b8(self.b7(p4)))
        h12 = self.h12(torch.cat([self.up(p5), p4], 1))
        h15 = self.h15(torch.cat([self.up(h12), p3], 1))
        h18 = self.h18(torch.cat([self.h16(h15), h12], 1))
        h21 = self.h21(torch.cat([self.h19(h18), p5], 1))
        outs, anchors, strides = [], [], []
        for i, (f, s) in enumerate(zip((h15, h18, h21), (8, 16, 32))):
            outs.append(torch.cat([self.cv2[i](f), self.cv3[i](f)], 1).flatten(2))
            H, W = f.shape[2:]
            gy, gx = torch.meshgrid(torch.arange(H, dtype=x.dtype) + 0.5, torch.arange(W, dtype=x.dtype) + 0.5, indexing="ij")
            anchors.append(torch.stack([gx, gy]).reshape(2, -1))
            strides.append(torch.full((1, H * W), float(s), dtype=x.dtype))
        out = torch.cat(outs, 2)
        a, st = torch.cat(anchors, 1), torch.cat(strides, 1)
        box, cls = out.split([4 * self.reg_max, self.nc], 1)
        b, _, n = box.shape
        dist = self.dfl(box.view(b, 4, self.reg_max, n).transpose(2, 1).softmax(1)).view(b, 4, n)
        lt, rb = dist.chunk(2, 1)
        x0y0, x1y1 = a - lt, a + rb
        xywh = torch.cat([(x0y0 + x1y1) / 2, x1y1 - x0y0], 1) * st
        return torch.cat([xywh, cls.sigmoid()], 1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", type=int, default=256)
    args = ap.parse_args()
    torch.manual_seed(0)
    model = YOLOv8n().eval()
    torch.onnx.export(model, torch.zeros(1, 3, args.size, args.size), args.out, input_names=["images"], output_names=["output0"], opset_version=17, dynamo=False)
    import onnx

    m = onnx.load(args.out)
    for k, v in {"names": "{" + ", ".join(f"{i}: '{n}'" for i, n in enumerate(NAMES)) + "}", "imgsz": f"[{args.size}, {args.size}]", "description": "YOLOv8n-architecture reference, untrained, for timing only"}.items():
        m.metadata_props.add(key=k, value=v)
    onnx.save(m, args.out)
    print("wrote", args.out, "parameters", parameters(model))


if __name__ == "__main__":
    main()
