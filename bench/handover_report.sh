#!/usr/bin/env bash
# The handover report of a paper-default mission, looked at as a person would: `kestrel demo` (seed
# 1000, the ONNX detector, three workers) writes report.html and report.pdf; the HTML is opened in
# headless Chromium and screenshotted, the PDF's pages rendered to PNG (tests/python/report_check.py),
# and both must hold one picture per flagged element plus one per accepted fine view, as report.json
# counts them. Then what U0's SQLite file holds for the mission, table by table (dbstat).
# Usage: bench/handover_report.sh [OUT, default out/handover-check]   (needs chromium and the e2e
# venv: run the e2e suite once, or pip install -r tests/python/requirements.txt into target/e2e-venv,
# or name another venv's python in PY)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/handover-check}"
py="${PY:-target/e2e-venv/bin/python}"
cargo build --release -q -p kestrel-cli
rm -rf "$out" && mkdir -p "$out/html" "$out/pdf"
target/release/kestrel demo --dir "$out/demo" | tee "$out/demo.txt"
report="$out/demo/report"
expected=$($py -c "import json,sys; r=json.load(open(sys.argv[1])); print(sum(1 + len(f['views']) for f in r['flagged']))" "$report/report.json")
html=$($py tests/python/report_check.py html "$report/report.html" "$out/html")
pdf=$($py tests/python/report_check.py pdf "$report/report.pdf" "$out/pdf")
$py - "$expected" "$html" "$pdf" <<'EOF'
import json, sys
expected, html, pdf = int(sys.argv[1]), json.loads(sys.argv[2]), json.loads(sys.argv[3])
problems = []
if html["images"] != expected or html["loaded"] != expected:
    problems.append(f"the HTML shows {html['loaded']} of {html['images']} pictures, expected {expected}")
if html["outside_requests"] or html["errors"]:
    problems.append(f"the HTML asked outside itself or failed: {html['outside_requests']} {html['errors']}")
if pdf["images"] != expected:
    problems.append(f"the PDF holds {pdf['images']} pictures, expected {expected}")
print(f"pictures expected {expected}; HTML {html['loaded']} loaded of {html['images']} in {html['defects']} defect cards; "
      f"PDF {pdf['images']} on {pdf['pages']} pages")
sys.exit("; ".join(problems) if problems else 0)
EOF
echo "look at: $out/html/report.png (the HTML, full page) and $out/pdf/page-*.png (the PDF's pages)"
ls -l "$report"/report.html "$report"/report.pdf
du -sb "$report/images"
$py - "$out/demo/kestrel.db" <<'EOF'
import sqlite3, sys
c = sqlite3.connect(f"file:{sys.argv[1]}?mode=ro", uri=True)
rows = c.execute("SELECT name, SUM(pgsize) FROM dbstat GROUP BY name ORDER BY 2 DESC").fetchall()
print(f"U0's database: {sum(b for _, b in rows)} bytes; the largest: " + ", ".join(f"{n} {b}" for n, b in rows[:8]))
print(f"shots: {c.execute('SELECT COUNT(*) FROM shots').fetchone()[0]} rows")
EOF
