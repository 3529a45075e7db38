"""KestrelNet: a YOLO-style anchor-free detector built from depthwise separable convolutions.

Backbone of depthwise separable blocks (stride 2 to 32), a light FPN+PAN neck, and decoupled
heads at strides 8, 16 and 32. The exported graph ends as YOLOv8 does: one tensor
[1, 4 + nc, N] with boxes (cx, cy, w, h) in input pixels and per-class sigmoid scores.
"""
import torch
import torch.nn as nn
import torch.nn.functional as F

NAMES = ["crack", "corrosion", "loosening", "deformation"]
STRIDES = (8, 16, 32)


# Activation after every convolution: "relu" fuses into ONNX Runtime's QLinearConv, so the INT8
# model needs no dequantise/quantise pair around each activation (SiLU does; see model card).
ACTIVATION = {"act": "relu"}


class Conv(nn.Module):
    """Convolution, batch norm, activation (ReLU, or SiLU as YOLOv8 uses)."""

    def __init__(self, c1, c2, k=3, s=1, g=1):
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, k // 2, groups=g, bias=False)
        self.bn = nn.BatchNorm2d(c2)
        self.act = nn.ReLU() if ACTIVATION["act"] == "relu" else nn.SiLU()

    def forward(self, x):
        return self.act(self.bn(self.conv(x)))


class DS(nn.Module):
    """Depthwise separable block: 3x3 depthwise (stride s) then 1x1 pointwise; residual when shapes allow."""

    def __init__(self, c1, c2, s=1, k=3):
        super().__init__()
        self.dw = Conv(c1, c1, k, s, g=c1)
        self.pw = Conv(c1, c2, 1)
        self.residual = s == 1 and c1 == c2

    def forward(self, x):
        y = self.pw(self.dw(x))
        return x + y if self.residual else y


class Head(nn.Module):
    """Decoupled head for one level: box distances (l, t, r, b) and class logits."""

    def __init__(self, c, nc):
        super().__init__()
        self.box = nn.Sequential(DS(c, c), nn.Conv2d(c, 4, 1))
        self.cls = nn.Sequential(DS(c, c), nn.Conv2d(c, nc, 1))
        nn.init.constant_(self.cls[-1].bias, -4.6)  # prior 1%: stable start for BCE
        nn.init.constant_(self.box[-1].bias, 1.0)

    def forward(self, x):
        return self.box(x), self.cls(x)


class KestrelNet(nn.Module):
    def __init__(self, nc=len(NAMES), w=(16, 32, 64, 128, 192)):
        super().__init__()
        self.nc = nc
        self.stem = Conv(3, w[0], 3, 2)
        self.s2 = nn.Sequential(DS(w[0], w[1], 2), DS(w[1], w[1]))
        self.s3 = nn.Sequential(DS(w[1], w[2], 2), DS(w[2], w[2]), DS(w[2], w[2]))
        self.s4 = nn.Sequential(DS(w[2], w[3], 2), DS(w[3], w[3]), DS(w[3], w[3]))
        self.s5 = nn.Sequential(DS(w[3], w[4], 2), DS(w[4], w[4], k=5))
        n3, n4, n5 = 64, 96, 128
        self.lat5 = Conv(w[4], n4, 1)
        self.top4 = DS(w[3] + n4, n4)
        self.lat4 = Conv(n4, n3, 1)
        self.top3 = DS(w[2] + n3, n3)
        self.down3 = DS(n3, n3, 2)
        self.bot4 = DS(n3 + n4, n4)
        self.down4 = DS(n4, n4, 2)
        self.bot5 = DS(n4 + n4, n5)
        self.heads = nn.ModuleList([Head(n3, nc), Head(n4, nc), Head(n5, nc)])
        self.export = False

    def levels(self, x):
        c3 = self.s3(self.s2(self.stem(x)))
        c4 = self.s4(c3)
        c5 = self.s5(c4)
        p5 = self.lat5(c5)
        p4 = self.top4(torch.cat([F.interpolate(p5, scale_factor=2.0, mode="nearest"), c4], 1))
        p4l = self.lat4(p4)
        p3 = self.top3(torch.cat([F.interpolate(p4l, scale_factor=2.0, mode="nearest"), c3], 1))
        n4 = self.bot4(torch.cat([self.down3(p3), p4], 1))
        n5 = self.bot5(torch.cat([self.down4(n4), p5], 1))
        return [p3, n4, n5]

    def forward(self, x):
        """Training: (ltrb distances in pixels [B, N, 4], class logits [B, N, nc], anchors [N, 2], strides [N]).
        Export: [B, 4 + nc, N] with (cx, cy, w, h) in pixels and class probabilities."""
        boxes, logits, anchors, strides = [], [], [], []
        for feat, head, s in zip(self.levels(x), self.heads, STRIDES):
            b, c = head(feat)
            B, _, H, W = b.shape
            boxes.append(b.flatten(2).transpose(1, 2))
            logits.append(c.flatten(2).transpose(1, 2))
            ys = torch.arange(H, dtype=x.dtype, device=x.device) + 0.5
            xs = torch.arange(W, dtype=x.dtype, device=x.device) + 0.5
            gy, gx = torch.meshgrid(ys, xs, indexing="ij")
            anchors.append(torch.stack([gx, gy], -1).reshape(-1, 2) * s)
            strides.append(torch.full((H * W,), float(s), dtype=x.dtype, device=x.device))
        anchors = torch.cat(anchors)
        strides = torch.cat(strides)
        ltrb = F.softplus(torch.cat(boxes, 1)) * strides[None, :, None]
        logits = torch.cat(logits, 1)
        if not self.export:
            return ltrb, logits, anchors, strides
        x0 = anchors[None, :, 0] - ltrb[..., 0]
        y0 = anchors[None, :, 1] - ltrb[..., 1]
        x1 = anchors[None, :, 0] + ltrb[..., 2]
        y1 = anchors[None, :, 1] + ltrb[..., 3]
        xywh = torch.stack([(x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0], -1)
        return torch.cat([xywh, logits.sigmoid()], -1).transpose(1, 2)


def parameters(model):
    return sum(p.numel() for p in model.parameters())


if __name__ == "__main__":
    m = KestrelNet()
    print("parameters", parameters(m))
    import time
    torch.set_num_threads(2)
    x = torch.randn(32, 3, 256, 256)
    opt = torch.optim.AdamW(m.parameters())
    for i in range(3):
        t = time.time()
        ltrb, logits, a, s = m(x)
        (ltrb.mean() + logits.mean()).backward()
        opt.step(); opt.zero_grad()
        print("train step batch 32:", time.time() - t)
