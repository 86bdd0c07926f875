"""pymovements' I-VT on the same samples as `cargo bench -p gazenav-gaze --bench events`.

Signal (identical formula in crates/gaze/benches/events.rs): N = 200 000 samples at 1000 Hz,
fixations of 250 ms on a 3 × 2 grid of positions 300 × 200 px apart, with ±2 px sinusoidal
"noise"; 0.05 deg/px. Pipeline timed: pixels → degrees, Savitzky–Golay velocity (21 samples =
20 ms, order 2), I-VT (30 deg/s, minimum fixation 70 ms) — the same work as the Rust detector with
`Threshold::Fixed(30)`. Prints samples per second (best of 5 runs).

    pip install pymovements
    python3 bench/ivt_pymovements.py
"""

import time

import numpy as np
from pymovements.events import ivt
from pymovements.transforms import numpy as tn

N = 200_000
RATE = 1000.0
DEG_PER_PX = 0.05


def signal():
    i = np.arange(N)
    k = i // 250
    x = 300.0 * (k % 3) + 2.0 * np.sin(i * 1.3)
    y = 200.0 * (k % 2) + 2.0 * np.cos(i * 1.7)
    return np.stack([x, y], axis=1)


def run(px):
    deg = px * DEG_PER_PX
    vel = tn.pos2vel(deg, sampling_rate=RATE, method="savitzky_golay", window_length=21, polyorder=2)
    return ivt(vel, minimum_duration=70, velocity_threshold=30.0)


def main():
    px = signal()
    ev = run(px)
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        run(px)
        best = min(best, time.perf_counter() - t0)
    print(f"pymovements I-VT: {len(ev.frame)} fixations, best {best * 1e3:.1f} ms for {N} samples = {N / best / 1e6:.2f} M samples/s")


if __name__ == "__main__":
    main()
