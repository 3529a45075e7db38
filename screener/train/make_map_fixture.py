"""Writes tests/fixtures/coco_map.json: random ground truth and detections (noisy copies, misses,
false positives, tied scores) and what pycocotools says about them, for the Rust mAP test."""
import contextlib
import io
import json
import os

import numpy as np
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

rng = np.random.default_rng(20261213)
classes = 4
gts, dets = [], []
for img in range(80):
    for _ in range(rng.integers(0, 4)):
        c = int(rng.integers(0, classes))
        w, h = rng.uniform(8, 120, 2)
        x, y = rng.uniform(0, 256 - w), rng.uniform(0, 256 - h)
        gts.append({"image": img, "class": c, "bbox": [x, y, w, h]})
        for _ in range(rng.integers(0, 3)):  # 0 = a miss, 2 = a duplicate
            j = rng.normal(0, 0.07, 4) * [w, h, w, h]
            dc = c if rng.random() > 0.1 else int(rng.integers(0, classes))
            dets.append({"image": img, "class": dc, "bbox": [x + j[0], y + j[1], max(1.0, w + j[2]), max(1.0, h + j[3])], "score": round(float(rng.uniform(0.05, 1)), 2)})
    for _ in range(rng.integers(0, 3)):  # false positives
        w, h = rng.uniform(8, 80, 2)
        dets.append({"image": img, "class": int(rng.integers(0, classes)), "bbox": [float(rng.uniform(0, 200)), float(rng.uniform(0, 200)), w, h], "score": round(float(rng.uniform(0.0, 0.7)), 2)})

gts = [{**g, "bbox": [float(v) for v in g["bbox"]]} for g in gts]
dets = [{**d, "bbox": [float(v) for v in d["bbox"]]} for d in dets]
coco = COCO()
coco.dataset = {
    "images": [{"id": i, "width": 256, "height": 256} for i in range(80)],
    "annotations": [{"id": k + 1, "image_id": g["image"], "category_id": g["class"], "bbox": g["bbox"], "area": g["bbox"][2] * g["bbox"][3], "iscrowd": 0} for k, g in enumerate(gts)],
    "categories": [{"id": c} for c in range(classes)],
}
with contextlib.redirect_stdout(io.StringIO()):
    coco.createIndex()
    dt = coco.loadRes([{"image_id": d["image"], "category_id": d["class"], "bbox": d["bbox"], "score": d["score"]} for d in dets])
    ev = COCOeval(coco, dt, "bbox")
    ev.evaluate()
    ev.accumulate()
    ev.summarize()
prec = ev.eval["precision"]  # [T, R, K, A, M]
per_class_50 = [float(np.mean(prec[0, :, k, 0, -1])) for k in range(classes)]
per_class = [float(np.mean(prec[:, :, k, 0, -1])) for k in range(classes)]
out = {
    "generator": "screener/train/make_map_fixture.py with pycocotools " + __import__("importlib.metadata").metadata.version("pycocotools"),
    "classes": classes,
    "ground_truth": gts,
    "detections": dets,
    "expected": {"map50_95": float(ev.stats[0]), "map50": float(ev.stats[1]), "ap50": per_class_50, "ap50_95": per_class},
}
path = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "coco_map.json")
json.dump(out, open(path, "w"), indent=0)
print(out["expected"])
