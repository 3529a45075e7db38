"""Train KestrelNet from scratch on a Kestrel data set (see README.md for the one command).

Assignment is FCOS-like: an anchor point is positive for a ground-truth box if it lies inside
the box, within 2.5 strides of its centre, on the level whose size range fits the box (the
smallest box wins ties; a box with no anchor takes its nearest stride-8 anchor). Losses:
BCE on class logits with IoU-aware targets for positives, and GIoU on the boxes.
Progress goes to stdout and to --log as one JSON line per epoch.
"""
import argparse
import glob
import json
import math
import os
import random
import time

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

import model as model_module
from model import NAMES, KestrelNet, parameters

# Box size (longest side, px at 256 input) each level is responsible for; overlapping on purpose.
LEVEL_RANGES = {8: (0, 80), 16: (48, 160), 32: (112, 1e9)}


def load_split(root, split, size):
    files = sorted(glob.glob(os.path.join(root, "images", split, "*.png")))
    imgs = np.zeros((len(files), size, size, 3), dtype=np.uint8)
    labels = []
    for i, f in enumerate(files):
        imgs[i] = np.asarray(Image.open(f).convert("RGB").resize((size, size)))
        lf = f.replace(os.sep + "images" + os.sep, os.sep + "labels" + os.sep)[:-4] + ".txt"
        rows = [list(map(float, l.split())) for l in open(lf) if l.strip()]
        labels.append(np.array(rows, dtype=np.float32).reshape(-1, 5))
    return files, torch.from_numpy(imgs).permute(0, 3, 1, 2).contiguous(), labels


def batch_targets(labels, size):
    m = max(1, max(len(l) for l in labels))
    boxes = torch.zeros(len(labels), m, 4)
    cls = torch.zeros(len(labels), m, dtype=torch.long)
    valid = torch.zeros(len(labels), m, dtype=torch.bool)
    for i, l in enumerate(labels):
        if len(l) == 0:
            continue
        t = torch.from_numpy(l)
        cx, cy, w, h = t[:, 1] * size, t[:, 2] * size, t[:, 3] * size, t[:, 4] * size
        boxes[i, : len(l)] = torch.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], -1)
        cls[i, : len(l)] = t[:, 0].long()
        valid[i, : len(l)] = True
    return boxes, cls, valid


def augment(imgs, labels):
    """Random flips and 90-degree turns (boxes follow), brightness and contrast jitter."""
    out, out_labels = [], []
    for img, l in zip(imgs, labels):
        l = l.copy()
        if random.random() < 0.5:
            img = img.flip(2)
            l[:, 1] = 1 - l[:, 1]
        if random.random() < 0.5:
            img = img.flip(1)
            l[:, 2] = 1 - l[:, 2]
        if random.random() < 0.5:  # transpose: swap x and y
            img = img.transpose(1, 2)
            l[:, [1, 2, 3, 4]] = l[:, [2, 1, 4, 3]]
        out.append(img)
        out_labels.append(l)
    x = torch.stack(out).float() / 255.0
    gain = torch.empty(x.shape[0], 1, 1, 1).uniform_(0.85, 1.15)
    mean = x.mean((1, 2, 3), keepdim=True)
    contrast = torch.empty(x.shape[0], 1, 1, 1).uniform_(0.85, 1.15)
    x = ((x - mean) * contrast + mean) * gain
    return x.clamp(0, 1), out_labels


def box_iou_giou(a, b):
    """IoU and GIoU of paired xyxy boxes."""
    ix0, iy0 = torch.max(a[..., 0], b[..., 0]), torch.max(a[..., 1], b[..., 1])
    ix1, iy1 = torch.min(a[..., 2], b[..., 2]), torch.min(a[..., 3], b[..., 3])
    inter = (ix1 - ix0).clamp(0) * (iy1 - iy0).clamp(0)
    area_a = (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1])
    area_b = (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
    union = area_a + area_b - inter + 1e-7
    iou = inter / union
    cx0, cy0 = torch.min(a[..., 0], b[..., 0]), torch.min(a[..., 1], b[..., 1])
    cx1, cy1 = torch.max(a[..., 2], b[..., 2]), torch.max(a[..., 3], b[..., 3])
    hull = (cx1 - cx0) * (cy1 - cy0) + 1e-7
    return iou, iou - (hull - union) / hull


def assign(anchors, strides, boxes, valid):
    """Index of the ground truth each anchor is positive for ([B, N], -1 for background)."""
    B, M, _ = boxes.shape
    ax, ay = anchors[:, 0][None, None], anchors[:, 1][None, None]
    x0, y0, x1, y1 = [boxes[..., k][..., None] for k in range(4)]
    inside = (ax > x0) & (ax < x1) & (ay > y0) & (ay < y1)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    r = 2.5 * strides[None, None]
    central = ((ax - cx).abs() < r) & ((ay - cy).abs() < r)
    side = torch.max(x1 - x0, y1 - y0)
    level_ok = torch.zeros_like(inside)
    for s, (lo, hi) in LEVEL_RANGES.items():
        level_ok |= (strides[None, None] == s) & (side >= lo) & (side <= hi)
    cand = inside & central & level_ok & valid[..., None]
    # A box that got no anchor takes its nearest stride-8 anchor.
    none = valid & ~cand.any(-1)
    if none.any():
        d = (ax - cx) ** 2 + (ay - cy) ** 2 + (strides[None, None] != 8) * 1e9
        nearest = d.argmin(-1)
        b_idx, m_idx = none.nonzero(as_tuple=True)
        cand[b_idx, m_idx, nearest[b_idx, m_idx]] = True
    area = ((x1 - x0) * (y1 - y0)).expand(-1, -1, anchors.shape[0])
    area = torch.where(cand, area, torch.full_like(area, 1e12))
    best = area.argmin(1)
    has = cand.any(1)
    return torch.where(has, best, torch.full_like(best, -1))


def loss_fn(out, boxes, cls, valid, nc):
    ltrb, logits, anchors, strides = out
    gt_idx = assign(anchors, strides, boxes, valid)
    pos = gt_idx >= 0
    num_pos = max(1, int(pos.sum()))
    pred = torch.cat([anchors[None] - ltrb[..., :2], anchors[None] + ltrb[..., 2:]], -1)
    target_cls = torch.zeros_like(logits)
    box_loss = logits.new_zeros(())
    if pos.any():
        b_idx, n_idx = pos.nonzero(as_tuple=True)
        g = gt_idx[b_idx, n_idx]
        gt_box = boxes[b_idx, g]
        iou, giou = box_iou_giou(pred[b_idx, n_idx], gt_box)
        box_loss = (1 - giou).mean()
        target_cls[b_idx, n_idx, cls[b_idx, g]] = 0.5 + 0.5 * iou.detach().clamp(0)
    cls_loss = F.binary_cross_entropy_with_logits(logits, target_cls, reduction="sum") / num_pos
    return cls_loss + 2.5 * box_loss, cls_loss.detach(), box_loss.detach()


class EMA:
    """Exponential moving average of the weights (decay ramps up over the first updates)."""

    def __init__(self, model, decay=0.999):
        import copy

        self.model = copy.deepcopy(model).eval()
        self.decay = decay
        self.updates = 0
        for p in self.model.parameters():
            p.requires_grad_(False)

    def update(self, model):
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / 500))
        with torch.no_grad():
            msd = model.state_dict()
            for k, v in self.model.state_dict().items():
                if v.dtype.is_floating_point:
                    v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
                else:
                    v.copy_(msd[k])


def nms_per_image(boxes, scores, iou_th):
    order = scores.argsort(descending=True)
    keep = []
    while order.numel() > 0:
        i = order[0]
        keep.append(int(i))
        if order.numel() == 1:
            break
        iou, _ = box_iou_giou(boxes[i][None].expand(order.numel() - 1, 4), boxes[order[1:]])
        order = order[1:][iou <= iou_th]
    return keep


@torch.no_grad()
def predict(model, x, conf=0.001, iou_th=0.6, max_det=100):
    model.export = True
    out = model(x).transpose(1, 2)  # [B, N, 4 + nc]
    model.export = False
    results = []
    for o in out:
        xywh, scores = o[:, :4], o[:, 4:]
        xyxy = torch.cat([xywh[:, :2] - xywh[:, 2:] / 2, xywh[:, :2] + xywh[:, 2:] / 2], 1)
        dets = []
        for c in range(scores.shape[1]):
            m = scores[:, c] > conf
            if m.any():
                b, s = xyxy[m], scores[m, c]
                if s.numel() > 300:
                    top = s.topk(300).indices
                    b, s = b[top], s[top]
                for k in nms_per_image(b, s, iou_th):
                    dets.append((b[k].tolist(), float(s[k]), c))
        dets.sort(key=lambda d: -d[1])
        results.append(dets[:max_det])
    return results


def coco_map(model, imgs, labels, size, batch=64):
    """mAP@0.5 and mAP@0.5:0.95 from pycocotools on a split."""
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    model.eval()
    images, anns, dets = [], [], []
    aid = 1
    for i in range(0, len(imgs), batch):
        x = imgs[i : i + batch].float() / 255.0
        for j, d in enumerate(predict(model, x)):
            k = i + j
            images.append({"id": k, "width": size, "height": size})
            for row in labels[k]:
                c, cx, cy, w, h = row
                anns.append({"id": aid, "image_id": k, "category_id": int(c), "bbox": [(cx - w / 2) * size, (cy - h / 2) * size, w * size, h * size], "area": float(w * h * size * size), "iscrowd": 0})
                aid += 1
            for (x0, y0, x1, y1), s, c in d:
                dets.append({"image_id": k, "category_id": c, "bbox": [x0, y0, x1 - x0, y1 - y0], "score": s})
    gt = COCO()
    gt.dataset = {"images": images, "annotations": anns, "categories": [{"id": i, "name": n} for i, n in enumerate(NAMES)]}
    gt.createIndex()
    if not dets:
        return 0.0, 0.0
    dt = gt.loadRes(dets)
    ev = COCOeval(gt, dt, "bbox")
    import contextlib, io

    with contextlib.redirect_stdout(io.StringIO()):
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    return float(ev.stats[1]), float(ev.stats[0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True, help="data set folder written by `kestrel dataset`")
    ap.add_argument("--out", default="runs/kestrelnet", help="folder for checkpoints and the log")
    ap.add_argument("--epochs", type=int, default=16)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--size", type=int, default=256, help="input side in pixels")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--val-every", type=int, default=4)
    ap.add_argument("--act", choices=["relu", "silu"], default="relu", help="activation after each convolution")
    args = ap.parse_args()
    model_module.ACTIVATION["act"] = args.act

    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    os.makedirs(args.out, exist_ok=True)
    log = open(os.path.join(args.out, "train_log.jsonl"), "a")

    t0 = time.time()
    _, train_x, train_y = load_split(args.data, "train", args.size)
    _, val_x, val_y = load_split(args.data, "val", args.size)
    print(f"loaded {len(train_x)} train / {len(val_x)} val images in {time.time() - t0:.0f}s", flush=True)

    model = KestrelNet()
    print("parameters", parameters(model), flush=True)
    decay, no_decay = [], []
    for n, p in model.named_parameters():
        (no_decay if p.ndim <= 1 else decay).append(p)
    opt = torch.optim.AdamW([{"params": decay, "weight_decay": 5e-4}, {"params": no_decay, "weight_decay": 0.0}], lr=args.lr)
    steps_per_epoch = len(train_x) // args.batch
    total = steps_per_epoch * args.epochs
    warmup = steps_per_epoch
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: (s + 1) / warmup if s < warmup else 0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * (s - warmup) / max(1, total - warmup)))
    )
    ema = EMA(model)
    step = 0
    for epoch in range(args.epochs):
        model.train()
        perm = torch.randperm(len(train_x))
        te = time.time()
        sums = np.zeros(3)
        for b in range(steps_per_epoch):
            idx = perm[b * args.batch : (b + 1) * args.batch]
            x, labels = augment([train_x[i] for i in idx], [train_y[i] for i in idx])
            boxes, cls, valid = batch_targets(labels, args.size)
            loss, lc, lb = loss_fn(model(x), boxes, cls, valid, model.nc)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            opt.step()
            sched.step()
            ema.update(model)
            step += 1
            sums += [float(loss), float(lc), float(lb)]
            if b % 20 == 0:
                print(f"epoch {epoch} batch {b}/{steps_per_epoch} loss {float(loss):.3f} cls {float(lc):.3f} box {float(lb):.3f}", flush=True)
        rec = {"epoch": epoch, "loss": sums[0] / steps_per_epoch, "cls_loss": sums[1] / steps_per_epoch, "box_loss": sums[2] / steps_per_epoch, "epoch_s": time.time() - te, "lr": sched.get_last_lr()[0]}
        if (epoch + 1) % args.val_every == 0 or epoch + 1 == args.epochs:
            rec["val_map50"], rec["val_map50_95"] = coco_map(ema.model, val_x, val_y, args.size)
        print(json.dumps(rec), flush=True)
        log.write(json.dumps(rec) + "\n")
        log.flush()
        torch.save({"model": ema.model.state_dict(), "epoch": epoch, "args": vars(args)}, os.path.join(args.out, "last.pt"))
    print(f"done in {time.time() - t0:.0f}s", flush=True)


if __name__ == "__main__":
    main()
