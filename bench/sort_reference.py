#!/usr/bin/env python3
"""Python reference for gazenav's SORT: the algorithm of abewley/sort's sort.py, written out
again here (same filterpy KalmanFilter settings, same SciPy assignment, same rules), timed the
way sort.py's demo times it (only the `update` calls).

    pip install filterpy scipy numpy
    python3 bench/sort_reference.py ../shared/data/mot15/TUD-Campus/det/det.txt \
        --out /tmp/sort_py.txt --repeat 20

Prints frames/second; `--out` writes the tracks in sort.py's output format so that they can be
compared with `gazenav track` (crates/perception/tests/data/sort_py_tud_campus.txt was written
this way).
"""
import argparse
import time

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment


def iou_batch(a, b):
    """IoU of boxes [x1,y1,x2,y2]: rows of `a` against rows of `b`."""
    b = np.expand_dims(b, 0)
    a = np.expand_dims(a, 1)
    xx1 = np.maximum(a[..., 0], b[..., 0])
    yy1 = np.maximum(a[..., 1], b[..., 1])
    xx2 = np.minimum(a[..., 2], b[..., 2])
    yy2 = np.minimum(a[..., 3], b[..., 3])
    inter = np.maximum(0.0, xx2 - xx1) * np.maximum(0.0, yy2 - yy1)
    area_a = (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1])
    area_b = (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
    return inter / (area_a + area_b - inter)


def to_z(b):
    w, h = b[2] - b[0], b[3] - b[1]
    return np.array([b[0] + w / 2.0, b[1] + h / 2.0, w * h, w / float(h)]).reshape((4, 1))


def to_box(x):
    w = np.sqrt(x[2] * x[3])
    h = x[2] / w
    return np.array([x[0] - w / 2.0, x[1] - h / 2.0, x[0] + w / 2.0, x[1] + h / 2.0]).reshape((1, 4))


class Track:
    def __init__(self, box, tid):
        kf = KalmanFilter(dim_x=7, dim_z=4)
        kf.F = np.eye(7)
        kf.F[0, 4] = kf.F[1, 5] = kf.F[2, 6] = 1.0
        kf.H = np.eye(4, 7)
        kf.R[2:, 2:] *= 10.0
        kf.P[4:, 4:] *= 1000.0
        kf.P *= 10.0
        kf.Q[-1, -1] *= 0.01
        kf.Q[4:, 4:] *= 0.01
        kf.x[:4] = to_z(box)
        self.kf = kf
        self.id = tid
        self.time_since_update = 0
        self.hits = 0
        self.hit_streak = 0
        self.age = 0

    def update(self, box):
        self.time_since_update = 0
        self.hits += 1
        self.hit_streak += 1
        self.kf.update(to_z(box))

    def predict(self):
        if self.kf.x[6] + self.kf.x[2] <= 0:
            self.kf.x[6] *= 0.0
        self.kf.predict()
        self.age += 1
        if self.time_since_update > 0:
            self.hit_streak = 0
        self.time_since_update += 1
        return to_box(self.kf.x)

    def state(self):
        return to_box(self.kf.x)


def associate(dets, trks, thr):
    if len(trks) == 0:
        return np.empty((0, 2), dtype=int), list(range(len(dets))), []
    iou = iou_batch(dets, trks)
    if min(iou.shape) > 0:
        a = (iou > thr).astype(np.int32)
        if a.sum(1).max() == 1 and a.sum(0).max() == 1:
            m = np.stack(np.where(a), axis=1)
        else:
            r, c = linear_sum_assignment(-iou)
            m = np.array(list(zip(r, c)))
    else:
        m = np.empty((0, 2), dtype=int)
    um_d = [d for d in range(len(dets)) if d not in m[:, 0]]
    um_t = [t for t in range(len(trks)) if t not in m[:, 1]]
    matches = []
    for p in m:
        if iou[p[0], p[1]] < thr:
            um_d.append(p[0])
            um_t.append(p[1])
        else:
            matches.append(p)
    return matches, um_d, um_t


class Sort:
    def __init__(self, max_age=1, min_hits=3, iou_threshold=0.3):
        self.max_age, self.min_hits, self.thr = max_age, min_hits, iou_threshold
        self.trackers = []
        self.frame_count = 0
        self.next_id = 1

    def update(self, dets):
        self.frame_count += 1
        trks = np.zeros((len(self.trackers), 4))
        bad = []
        for t in range(len(self.trackers)):
            trks[t] = self.trackers[t].predict()[0]
            if np.any(np.isnan(trks[t])):
                bad.append(t)
        trks = np.ma.compress_rows(np.ma.masked_invalid(trks))
        for t in reversed(bad):
            self.trackers.pop(t)
        matches, um_d, _ = associate(dets, trks, self.thr)
        for d, t in matches:
            self.trackers[t].update(dets[d, :])
        for d in um_d:
            self.trackers.append(Track(dets[d, :], self.next_id))
            self.next_id += 1
        ret = []
        i = len(self.trackers)
        for trk in reversed(self.trackers):
            b = trk.state()[0]
            if trk.time_since_update < 1 and (trk.hit_streak >= self.min_hits or self.frame_count <= self.min_hits):
                ret.append((b, trk.id))
            i -= 1
            if trk.time_since_update > self.max_age:
                self.trackers.pop(i)
        return ret


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("det")
    ap.add_argument("--out")
    ap.add_argument("--repeat", type=int, default=10)
    args = ap.parse_args()
    seq = np.loadtxt(args.det, delimiter=",")
    nframes = int(seq[:, 0].max())
    frames = []
    for f in range(1, nframes + 1):
        d = seq[seq[:, 0] == f, 2:6].copy()
        d[:, 2:4] += d[:, 0:2]
        frames.append(d)
    best = float("inf")
    for _ in range(args.repeat):
        tracker = Sort()
        out = []
        total = 0.0
        for f, d in enumerate(frames):
            t0 = time.perf_counter()
            res = tracker.update(d)
            total += time.perf_counter() - t0
            out.extend((f + 1, tid, b) for b, tid in res)
        best = min(best, total)
    print("frames %d, best of %d runs: %.4f s, %.1f frames/s" % (nframes, args.repeat, best, nframes / best))
    if args.out:
        with open(args.out, "w") as fh:
            for f, tid, b in out:
                fh.write("%d,%d,%.2f,%.2f,%.2f,%.2f,1,-1,-1,-1\n" % (f, tid, b[0], b[1], b[2] - b[0], b[3] - b[1]))


if __name__ == "__main__":
    main()
