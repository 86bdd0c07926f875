"""pymovements' I-VT and REMoDNaV 1.1.2 on the samples of gazenav's `speed` example.

    python bench/speed_compare.py [ANDERSSON_DIR]

Sample sets (identical to crates/gaze/examples/speed.rs): `synthetic`, 200 000 samples at
1000 Hz, 0.05 deg/px (formula of bench/ivt_pymovements.py); and, given a folder, every Andersson
et al. (2017) file (500 Hz, 0.030923 deg/px; x = y = 0 is a missing sample, NaN). Timed, best of
5 (REMoDNaV: best of 3), reading excluded:
  * pymovements 0.28.0: pixels -> degrees, pos2vel Savitzky-Golay (20 ms window, order 2), ivt
    (30 deg/s, 70 ms minimum fixation); files with NaN in an edge window, which SciPy 1.17's
    savgol_filter (mode 'interp') rejects, use mode 'nearest';
  * REMoDNaV 1.1.2: EyegazeClassifier.preproc + classification (its defaults), per file from the
    first to the last valid sample (as bench/remodnav_andersson.py).
"""

import glob
import logging
import os
import sys
import time

import numpy as np
from pymovements.events import ivt
from pymovements.transforms import numpy as tn
import remodnav.clf as C
from remodnav.clf import EyegazeClassifier

logging.disable(logging.WARNING)


def synthetic():
    i = np.arange(200_000)
    k = i // 250
    x = 300.0 * (k % 3) + 2.0 * np.sin(i * 1.3)
    y = 200.0 * (k % 2) + 2.0 * np.cos(i * 1.7)
    return np.stack([x, y], axis=1)


def andersson(d):
    out = []
    for f in sorted(glob.glob(os.path.join(d, "*.csv"))):
        a = np.genfromtxt(f, delimiter=",", names=True)
        x, y = a["x_px"].astype(float), a["y_px"].astype(float)
        miss = (x == 0) & (y == 0)
        x[miss] = np.nan
        y[miss] = np.nan
        out.append(np.stack([x, y], axis=1))
    return out


def pm_ivt(files, rate, dpp):
    w = int(round(0.02 * rate)) | 1  # 20 ms, odd
    for px in files:
        kw = dict(sampling_rate=rate, method="savitzky_golay", window_length=w, polyorder=2)
        try:
            vel = tn.pos2vel(px * dpp, **kw)
        except ValueError:
            # NaN in an edge window (SciPy 1.17's savgol_filter mode 'interp'): mode 'nearest'.
            vel = tn.pos2vel(px * dpp, mode="nearest", **kw)
        ivt(vel, minimum_duration=int(round(0.07 * rate)), velocity_threshold=30.0)


def remodnav(files, rate, dpp):
    for px in files:
        ok = np.where(~np.isnan(px[:, 0]))[0]
        a, b = ok[0], ok[-1] + 1
        data = np.rec.fromarrays([px[a:b, 0].copy(), px[a:b, 1].copy()], names="x,y")
        clf = EyegazeClassifier(px2deg=dpp, sampling_rate=rate)
        try:
            pp = clf.preproc(data.copy())
        except ValueError:
            # SciPy 1.17's savgol_filter rejects NaN in an edge window (bench/remodnav_andersson.py).
            orig = C.savgol_filter
            C.savgol_filter = lambda s, w, o: orig(s, w, o, mode="nearest")
            pp = clf.preproc(data.copy())
            C.savgol_filter = orig
        clf(pp)


def best(f, k):
    t = float("inf")
    for _ in range(k):
        t0 = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - t0)
    return t


def main():
    sets = [("synthetic", [synthetic()], 1000.0, 0.05)]
    if len(sys.argv) > 1:
        sets.append(("andersson", andersson(sys.argv[1]), 500.0, 0.030923))
    for name, files, rate, dpp in sets:
        n = sum(len(f) for f in files)
        for label, fn, k in [
            ("pymovements 0.28.0 I-VT 30 °/s", pm_ivt, 5),
            ("REMoDNaV 1.1.2", remodnav, 3),
        ]:
            t = best(lambda: fn(files, rate, dpp), k)
            print(f"{name}\t{label}\t{n} samples\t{t * 1e3:.1f} ms\t{n / t * 1e-6:.2f} M samples/s", flush=True)


if __name__ == "__main__":
    main()
