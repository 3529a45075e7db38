"""Two calibration tables measured with the same command and seed (the same elements, views and
qualities), e.g. before and after a change to the renderer:

    kestrel screener calibrate --out /tmp/before.json    # on the old build
    kestrel screener calibrate --out /tmp/after.json     # on the new build
    python3 screener/train/compare_calibrations.py /tmp/before.json /tmp/after.json

Per truth state: the two-sample Kolmogorov-Smirnov distance of c_coarse over all quality bins, its
critical value at alpha = 0.001, the means, and the paired absolute differences of c_coarse (the
same element scored under both). Exits 1 when a state's distance exceeds the critical value: the
surrogate's table no longer describes the detector on the new renders and must be re-measured.
"""

import json
import sys

STATES = ["crack", "corrosion", "loosening", "deformation", "clean"]
C_ALPHA = 1.949  # c(0.001)


def ks(x, y):
    x, y = sorted(x), sorted(y)
    i = j = 0
    d = 0.0
    while i < len(x) and j < len(y):
        v = min(x[i], y[j])
        while i < len(x) and x[i] <= v:
            i += 1
        while j < len(y) and y[j] <= v:
            j += 1
        d = max(d, abs(i / len(x) - j / len(y)))
    return d


def main(before_path, after_path):
    before, after = json.load(open(before_path)), json.load(open(after_path))
    if before["bins"] != after["bins"] or len(before["cells"]) != len(after["cells"]):
        sys.exit("the tables were measured with different bins")
    bins = before["bins"]
    failed = False
    for state, name in enumerate(STATES):
        old, new = [], []
        for b in range(bins):
            for s_old, s_new in zip(before["cells"][state * bins + b], after["cells"][state * bins + b]):
                old.append(max(s_old))
                new.append(max(s_new))
        n = len(old)
        diffs = sorted(abs(a - b) for a, b in zip(old, new))
        d = ks(old, new)
        crit = C_ALPHA * ((2 * n) / (n * n)) ** 0.5
        failed |= d > crit
        print(
            f"{name:12s} n={n} KS D(c_coarse)={d:.3f} (critical {crit:.3f})"
            f"  mean {sum(old) / n:.4f} -> {sum(new) / n:.4f}"
            f"  |paired difference| median {diffs[n // 2]:.4f} p90 {diffs[int(n * 0.9)]:.4f}"
        )
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
