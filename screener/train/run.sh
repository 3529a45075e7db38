#!/usr/bin/env bash
# Rebuilds the shipped screener from nothing: data set, training, ONNX export, INT8
# quantisation, the timing reference, the test fixtures and the surrogate's calibration table.
# CI does not run this; it takes about 35 minutes on 2 CPU cores. Progress: $RUNS/train.out.
#
#   screener/train/run.sh            # from the repository root
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV=${VENV:-target/screener-venv}
DATA=${DATA:-target/screener-data}
RUNS=${RUNS:-target/screener-runs}
EPOCHS=${EPOCHS:-16}
MODELS=screener/models
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/pip" install -q -r screener/train/requirements.txt
PY="$VENV/bin/python"
cargo build --release -p kestrel-cli
KESTREL=target/release/kestrel
[ -f "$DATA/data.yaml" ] || $KESTREL dataset --out "$DATA" --images 6800 --seed 0
mkdir -p "$RUNS"
(cd screener/train && "$PY" train.py --data "../../$DATA" --out "../../$RUNS" --epochs "$EPOCHS") | tee "$RUNS/train.out"
(cd screener/train && "$PY" export.py --weights "../../$RUNS/last.pt" --out "../../$MODELS/kestrelnet-256.onnx")
(cd screener/train && "$PY" export.py --weights "../../$RUNS/last.pt" --out ../tests/fixtures/kestrelnet-256-v5.onnx --layout v5)
mkdir -p "$MODELS/reference"
(cd screener/train && "$PY" quantize.py --model "../../$MODELS/kestrelnet-256.onnx" --data "../../$DATA" --out "../../$MODELS/kestrelnet-256-int8.onnx" --activations uint8)
(cd screener/train && "$PY" quantize.py --model "../../$MODELS/kestrelnet-256.onnx" --data "../../$DATA" --out "../../$MODELS/reference/kestrelnet-256-int8-s8s8.onnx" --activations int8)
(cd screener/train && "$PY" reference.py --out "../../$MODELS/reference/yolov8n-arch-256.onnx")
(cd screener/train && "$PY" quantize.py --model "../../$MODELS/reference/yolov8n-arch-256.onnx" --data "../../$DATA" --out "../../$MODELS/reference/yolov8n-arch-256-int8.onnx" --activations uint8)
(cd screener/train && "$PY" make_ort_fixture.py && "$PY" make_map_fixture.py)
# The same FP32 model without metadata, for the sidecar test.
"$PY" -c "import onnx; m = onnx.load('$MODELS/kestrelnet-256.onnx'); del m.metadata_props[:]; onnx.save(m, 'screener/tests/fixtures/kestrelnet-256-nometa.onnx')"
cargo build --release -p kestrel-cli   # embeds nothing new yet; calibrate measures the new model
$KESTREL screener calibrate --out core/data/screener_calibration.json
echo "done: commit $MODELS, screener/tests/fixtures and core/data/screener_calibration.json"
