"""REMoDNaV 1.1.2 on the Andersson 2017 dev set: per-sample label CSVs for gazenav's evaluate
example (--labels), and the time REMoDNaV takes (preproc + classification) on the same samples.

    python bench/remodnav_andersson.py SRC DST [--true-rate]

By default every file is classified at 500 Hz, as the dataset's README reference does. Three files
(UH47_img_Europe, UH47_video_BergoDalbana, UL47_img_konijntjes) have 5 ms timestamps (200 Hz);
`--true-rate` gives REMoDNaV each file's rate from the median timestamp step instead (files
without timestamps: 500 Hz), as gazenav's detector does."""
import sys, os, glob, time, logging
import numpy as np
from remodnav.clf import EyegazeClassifier
logging.disable(logging.WARNING)
src, dst = sys.argv[1], sys.argv[2]
true_rate = '--true-rate' in sys.argv[3:]
MAP = {'FIXA': 'fixation', 'PURS': 'pursuit', 'SACC': 'saccade', 'ISAC': 'saccade',
       'HPSO': 'pso', 'LPSO': 'pso', 'IHPS': 'pso', 'ILPS': 'pso'}
total, n = 0.0, 0
for f in sorted(glob.glob(os.path.join(src, '*.csv'))):
    d = np.genfromtxt(f, delimiter=',', names=True)
    x, y = d['x_px'].astype(float), d['y_px'].astype(float)
    miss = (x == 0) & (y == 0)
    x[miss] = np.nan; y[miss] = np.nan
    ok = np.where(~miss)[0]
    a, b = ok[0], ok[-1] + 1
    lab = np.array(['other'] * len(x), dtype=object)
    sr = 500.0
    if true_rate and np.isfinite(d['t_us']).sum() > 2:
        sr = float(round(1e6 / np.nanmedian(np.diff(d['t_us']))))
    clf = EyegazeClassifier(px2deg=0.030923, sampling_rate=sr)
    t0 = time.perf_counter()
    data = np.rec.fromarrays([x[a:b].copy(), y[a:b].copy()], names='x,y')
    try:
        pp = clf.preproc(data.copy())
    except ValueError:
        # SciPy 1.17's savgol_filter (mode 'interp') rejects NaN in an edge window; REMoDNaV was
        # written against older SciPy. Edge windows fall back to mode 'nearest' for this file.
        import remodnav.clf as C
        orig = C.savgol_filter
        C.savgol_filter = lambda a, w, o: orig(a, w, o, mode='nearest')
        pp = clf.preproc(data.copy())
        C.savgol_filter = orig
        print('fallback savgol mode nearest:', os.path.basename(f), file=sys.stderr)
    ev = clf(pp)
    total += time.perf_counter() - t0
    n += len(x)
    for e in ev:
        s, t = int(round(e['start_time'] * sr)), int(round(e['end_time'] * sr))
        lab[a + s:a + t] = MAP[e['label']]
    with open(os.path.join(dst, os.path.basename(f)), 'w') as o:
        o.write('t_ns,x_px,y_px,label\n')
        for i in range(len(x)):
            o.write(f'{i * 2000000},,,{lab[i]}\n')
print(f'REMoDNaV: {n} samples in {total:.3f} s (preproc + classify)', file=sys.stderr)
