#!/usr/bin/env python3
"""PyTorch (eager, CPU) twin of gazenav's Gaze2Nav networks, for the speed comparison of
`crates/train/benches/speed.rs` (docs/models.md, "Speed").

Layer for layer as the Burn code in crates/models (same shapes and parameter counts: the twin
prints its counts, `GAZENAV_BENCH_PROFILE=1 cargo bench -p gazenav-train --bench speed -- ssm`
prints Burn's, and `--burn-bench BINARY` runs that bench binary and stops with an error when any
count differs, so the twin cannot drift from the models unnoticed):
- EfficientNet: torchvision's own `efficientnet_b0().features` (paper) and torchvision's
  `EfficientNet` class with the small variant's MBConv settings (tiny); the classifier is not
  used (Burn builds none);
- FrameTokenizer: every distinct image of the batch through the EfficientNet once, global
  token = Linear(pooled head), patch tokens = Linear(stage map of the current frame);
- pre-norm Transformer layer with explicit attention weights (q, k, v, o Linear with bias,
  attention dropout 0, residual/FF dropout 0.1, GELU), as gazenav_models::attention;
- Gaze Predictor (with its history candidate), Motion Planner, ViNT (`vint`: the Motion Planner
  without its mask stream, as gazenav's ViNT) and the pooled-token ViNT (`vint_pooled`), their losses (incl. the KL attention term against a
  frozen partner), AdamW (PyTorch defaults, lr 1e-4, weight decay 0.01), clip_grad_norm_ 1.0.

Timed (median of several reps after warm-up, 2 threads): one training step per model per preset
(batch 64 in 8 runs of 8 consecutive samples, so 104 distinct frames, input 64×85, T = 5, k = 2),
and the deployed control step (batch 1) with the per-frame feature cache, cached and uncached.
Prints one JSON object.

Usage: /tmp/tv/bin/python bench/gaze2nav_twin.py [--presets tiny,paper] [--reps N] [--profile]
       [--only train,control] [--threads 2] [--out F] [--burn-bench target/release/deps/speed-HASH]
"""
import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from collections import deque
from functools import partial

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision
from torchvision.models.efficientnet import EfficientNet, MBConvConfig, efficientnet_b0

INPUT = (64, 85)
PAST, FUTURE = 5, 2
BATCH, RUN_LEN = 64, 8
CAMERA = (160, 120)  # (w, h) of the synthetic instance masks (the simulator's default camera)
TAU = 5
SIGMA = 10.0 * INPUT[1] / 1600.0
ALPHA = BETA = 0.5
KL_EPS = 1e-8


class Preset:
    def __init__(self, name):
        self.name = name
        if name == "tiny":
            self.d, self.heads, self.ff, self.layers = 64, 4, 128, 2
            self.patch_stage, self.patch_ch, self.head_ch = 3, 64, 128
            self.gaze_cnn = (8, 16, 16)
        elif name == "paper":
            self.d, self.heads, self.ff, self.layers = 512, 4, 2048, 4
            self.patch_stage, self.patch_ch, self.head_ch = 4, 112, 1280
            self.gaze_cnn = (32, 64, 64)
        else:
            raise ValueError(name)
        self.dropout = 0.1
        self.grid = (4, 6)

    @property
    def patches(self):
        return self.grid[0] * self.grid[1]

    def features(self):
        if self.name == "paper":
            return efficientnet_b0().features  # stem, 7 stages, head conv 320 → 1280
        b = partial(MBConvConfig, width_mult=1.0, depth_mult=1.0)
        setting = [b(1, 3, 1, 16, 16, 1), b(4, 3, 2, 16, 24, 1), b(4, 5, 2, 24, 40, 2), b(4, 3, 2, 40, 64, 1)]
        return EfficientNet(setting, dropout=0.0, stochastic_depth_prob=0.1, last_channel=128).features


def count(m):
    return sum(p.numel() for p in m.parameters())


class FrameTokenizer(nn.Module):
    def __init__(self, p, in_channels):
        super().__init__()
        self.net = p.features()
        self.glob = nn.Linear(p.head_ch, p.d)
        self.patch = nn.Linear(p.patch_ch, p.d)
        self.patch_stage, self.in_channels, self.d = p.patch_stage, in_channels, p.d

    def forward(self, images, index, batch, steps, with_patches=True):
        x = images.repeat(1, 3, 1, 1) if self.in_channels == 1 else images
        stage = None
        for i, layer in enumerate(self.net):
            x = layer(x)
            if i == self.patch_stage + 1:  # features[0] is the stem
                stage = x
        pooled = x.mean((2, 3))
        g = self.glob(pooled)[index].reshape(batch, steps, self.d)
        if not with_patches:
            return g, None
        cur = index.view(batch, steps)[:, -1]
        return g, self.patch(stage[cur].flatten(2).transpose(1, 2))


class GazeCnn(nn.Module):
    def __init__(self, p):
        super().__init__()
        c_in, (h, w), convs = 1, INPUT, []
        for c in p.gaze_cnn:
            convs.append(nn.Conv2d(c_in, c, 3, stride=2, padding=1))
            c_in, h, w = c, math.ceil(h / 2), math.ceil(w / 2)
        self.convs = nn.ModuleList(convs)
        self.proj = nn.Linear(c_in * h * w, p.d)

    def forward(self, hm):
        b, t, h, w = hm.shape
        y = hm.reshape(b * t, 1, h, w)
        for c in self.convs:
            y = F.silu(c(y))
        return self.proj(y.flatten(1)).reshape(b, t, -1)


def sinusoidal(n, d):
    v = torch.zeros(n, d)
    for p in range(n):
        for i in range(d):
            a = p / 10000 ** ((2 * (i // 2)) / d)
            v[p, i] = math.sin(a) if i % 2 == 0 else math.cos(a)
    return v


class Mlp(nn.Module):
    def __init__(self, widths):
        super().__init__()
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths, widths[1:]))

    def forward(self, x):
        for i, l in enumerate(self.layers):
            x = l(x)
            if i + 1 < len(self.layers):
                x = F.relu(x)
        return x


class Mha(nn.Module):
    """burn::nn::attention::MultiHeadAttention: q, k, v, o Linear with bias, softmax weights."""

    def __init__(self, d, heads):
        super().__init__()
        self.q, self.k, self.v, self.o = (nn.Linear(d, d) for _ in range(4))
        self.h, self.dk = heads, d // heads

    def forward(self, x):
        b, s, d = x.shape
        sp = lambda t: t.view(b, s, self.h, self.dk).transpose(1, 2)
        q, k, v = sp(self.q(x)), sp(self.k(x)), sp(self.v(x))
        w = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(self.dk), dim=-1)
        return self.o((w @ v).transpose(1, 2).reshape(b, s, d)), w


class EncoderLayer(nn.Module):
    def __init__(self, p):
        super().__init__()
        self.norm1, self.attn, self.norm2 = nn.LayerNorm(p.d), Mha(p.d, p.heads), nn.LayerNorm(p.d)
        self.ff1, self.ff2, self.drop = nn.Linear(p.d, p.ff), nn.Linear(p.ff, p.d), nn.Dropout(p.dropout)

    def forward(self, x):
        a, w = self.attn(self.norm1(x))
        x = x + self.drop(a)
        h = self.drop(F.gelu(self.ff1(self.norm2(x))))
        return x + self.drop(self.ff2(h)), w


class Encoder(nn.Module):
    def __init__(self, p):
        super().__init__()
        self.layers = nn.ModuleList(EncoderLayer(p) for _ in range(p.layers))

    def forward(self, x):
        for l in self.layers:
            x, w = l(x)
        return x, w


def attention_map(w, readout, start, n):
    a = w[:, :, readout, start:start + n].mean(1)
    return a / a.sum(1, keepdim=True).clamp_min(1e-12)


def kl(p, q):
    return (p * ((p + KL_EPS).log() - (q + KL_EPS).log())).sum(1).mean()


def token(d):
    return nn.Parameter(torch.randn(1, 1, d) * 0.02)


def grid_cells(n, g):
    """Cell of each of n pixels along an axis of g cells and its offset from the cell centre (cells)."""
    u = (torch.arange(n, dtype=torch.float64) + 0.5) / n * g
    c = u.floor().clamp(max=g - 1)
    return c.long(), (u - c - 0.5).float()


def grid_pool(x, grid, mean):
    """[B, T, H, W] → [B, T, h, w]: sum (or mean) over equal cells, as gazenav_models::tokens::grid_pool."""
    h, w = x.shape[-2:]
    (cy, _), (cx, _) = grid_cells(h, grid[0]), grid_cells(w, grid[1])
    ay, ax = F.one_hot(cy, grid[0]).T.float(), F.one_hot(cx, grid[1]).float()  # [gh, H], [W, gw]
    if mean:
        ay, ax = ay / ay.sum(1, keepdim=True), ax / ax.sum(0, keepdim=True)
    return ay @ x @ ax


def history_features(hm, grid):
    """Per-patch gaze-history features [B, h·w, 3T], as gazenav_models::gaze_predictor::history_features."""
    b, t, h, w = hm.shape
    p = hm / hm.sum((2, 3), keepdim=True).clamp_min(1e-12)
    (_, oy), (_, ox) = grid_cells(h, grid[0]), grid_cells(w, grid[1])
    m, mx, my = grid_pool(p, grid, False), grid_pool(p * ox, grid, False), grid_pool(p * oy[:, None], grid, False)
    return torch.stack([m, mx, my], 2).reshape(b, t * 3, grid[0] * grid[1]).transpose(1, 2)


def history_anchor(hm):
    """The newest non-empty heatmap's centroid [B, 2] (the image centre if none) and whether there
    is one [B], as gazenav_models::gaze_predictor::history_anchor."""
    b, t, h, w = hm.shape
    mass = hm.sum((2, 3))
    gx, gy = (torch.arange(w) + 0.5) / w, (torch.arange(h) + 0.5) / h
    safe = mass.clamp_min(1e-12)
    cx, cy = (hm * gx).sum((2, 3)) / safe, (hm * gy[:, None]).sum((2, 3)) / safe
    present = mass > 1e-6
    point, valid = torch.full((b, 2), 0.5), torch.zeros(b)
    for j in range(t):
        here = present[:, j]
        point = torch.where(here[:, None], torch.stack([cx[:, j], cy[:, j]], 1), point)
        valid = torch.where(here, torch.ones(b), valid)
    return point, valid


class GazePredictor(nn.Module):
    def __init__(self, p):
        super().__init__()
        self.p = p
        self.frames, self.heatmaps = FrameTokenizer(p, 3), GazeCnn(p)
        self.readout_visual, self.readout_gaze = token(p.d), token(p.d)
        self.visual, self.gaze = Encoder(p), Encoder(p)
        self.head = Mlp([3 * p.d + 3 * PAST + 1, p.d, 3])
        self.history_head = Mlp([2 * p.d, p.d, 3])
        self.register_buffer("pos_v", sinusoidal(PAST + 1 + p.patches, p.d), persistent=False)
        self.register_buffer("pos_g", sinusoidal(PAST, p.d), persistent=False)
        gh, gw = p.grid
        c = [[(col + 0.5) / gw, (row + 0.5) / gh] for row in range(gh) for col in range(gw)]
        self.register_buffer("centres", torch.tensor(c), persistent=False)
        self.register_buffer("size", torch.tensor([1.0 / gw, 1.0 / gh]), persistent=False)

    def coverage(self, masks):
        return grid_pool(masks, self.p.grid, True).flatten(1)  # [B, h·w]

    def from_tokens(self, glob, patches, gaze_tokens, history, anchor, people):
        b, steps, d = glob.shape
        n = patches.shape[1]
        vis = torch.cat([glob, patches], 1) + self.pos_v
        vo, w = self.visual(torch.cat([self.readout_visual.expand(b, 1, d), vis], 1))
        att = attention_map(w, 0, 1 + steps, n)
        g = gaze_tokens + self.pos_g
        go, _ = self.gaze(torch.cat([self.readout_gaze.expand(b, 1, d), g], 1))
        rv, rg = vo[:, 0], go[:, 0]
        hist = self.history_head(torch.cat([rv, rg], 1))  # the history candidate's score, offset
        hp = vo[:, 1 + steps:1 + steps + n]
        x = torch.cat([hp, rv[:, None].expand(b, n, d), rg[:, None].expand(b, n, d), history, people[..., None]], 2)
        out = self.head(x.reshape(b * n, -1)).reshape(b, n, 3)
        point, valid = anchor
        scores = torch.cat([out[..., 0], hist[:, :1] + (valid[:, None] - 1.0) * 1e4], 1)
        score = torch.softmax(scores, 1)  # n patch candidates and the history candidate
        points = self.centres + 0.5 * torch.tanh(out[..., 1:]) * self.size
        hist_point = point + 0.5 * torch.tanh(hist[:, 1:3]) * self.size
        points = torch.cat([points, hist_point[:, None]], 1)
        return (points * score[..., None]).sum(1).clamp(0.0, 1.0), att

    def forward(self, fb, heatmaps, people):
        g, pt = self.frames(*fb)
        return self.from_tokens(g, pt, self.heatmaps(heatmaps), history_features(heatmaps, self.p.grid),
                                history_anchor(heatmaps), self.coverage(people))


class MotionPlanner(nn.Module):
    """gazenav_models::planner::MotionPlanner; without its mask stream (masks=False) it is
    gazenav's ViNT (`vint`: the same tokens, Transformer and decoder)."""

    def __init__(self, p, masks=True):
        super().__init__()
        self.p = p
        self.frames = FrameTokenizer(p, 3)
        self.masks = FrameTokenizer(p, 1) if masks else None
        self.modality = nn.Parameter(torch.randn(2 if masks else 1, p.d) * 0.02)
        self.readout = token(p.d)
        self.saliency_tag = token(p.d) if masks else None
        self.encoder = Encoder(p)
        self.head = Mlp([(PAST + 2) * p.d, 256, 128, 64, 32, 2 * FUTURE])
        self.register_buffer("pos", sinusoidal(PAST + 1 + p.patches, p.d), persistent=False)

    def coverage(self, masks):
        return grid_pool(masks, self.p.grid, True).flatten(1)  # [B, h·w]

    def from_tokens(self, fg, fp, mg=None, mp=None, coverage=None):
        b, steps, d = fg.shape
        seq = [self.readout.expand(b, 1, d)]
        if self.masks is None:
            seq.append(torch.cat([fg, fp], 1) + self.pos + self.modality[0])
        else:
            fp = fp + coverage[..., None] * self.saliency_tag
            seq.append(torch.cat([fg, fp], 1) + self.pos + self.modality[0])
            seq.append(torch.cat([mg, mp], 1) + self.pos + self.modality[1])
        out, w = self.encoder(torch.cat(seq, 1))
        att = attention_map(w, 0, 1 + steps, fp.shape[1])
        return self.head(out[:, :1 + steps].flatten(1)).reshape(b, FUTURE, 2).cumsum(1), att

    def forward(self, fb, mb=None):
        fg, fp = self.frames(*fb)
        if self.masks is None:
            return self.from_tokens(fg, fp)
        mg, mp = self.masks(*mb)
        images, index, batch, steps = mb
        return self.from_tokens(fg, fp, mg, mp, self.coverage(images[index.view(batch, steps)[:, -1]]))


class Vint(nn.Module):
    """gazenav_models::vint::Vint (`vint_pooled`): one pooled token per frame, as visualnav-transformer."""

    def __init__(self, p):
        super().__init__()
        self.frames, self.encoder = FrameTokenizer(p, 3), Encoder(p)
        self.head = Mlp([(PAST + 1) * p.d, 256, 128, 64, 32, 2 * FUTURE])
        self.register_buffer("pos", sinusoidal(PAST + 1, p.d), persistent=False)

    def forward(self, fb):
        g, _ = self.frames(*fb, with_patches=False)
        b = g.shape[0]
        h, _ = self.encoder(g + self.pos)
        return self.head(h.reshape(b, -1)).reshape(b, FUTURE, 2).cumsum(1)


def gaze_loss(g_hat, g, valid, attn, alpha):
    dist = ((g_hat - g) ** 2).sum(1).add(1e-12).sqrt()
    task = (dist * valid).sum() / valid.sum().clamp_min(1.0)
    return (1 - alpha) * task + alpha * kl(*attn), task


def planner_loss(pred, truth, attn, beta):
    task = F.mse_loss(pred, truth)
    if attn is None or beta == 0:
        return (1 - beta) * task, task
    return (1 - beta) * task + beta * kl(*attn), task


def synthetic_batch(seed=0):
    """8 runs of 8 consecutive samples: each run needs 8 + T = 13 distinct frames (104 in all)."""
    g = torch.Generator().manual_seed(seed)
    runs, per_run = BATCH // RUN_LEN, RUN_LEN + PAST
    u = runs * per_run
    idx = [r * per_run + j + s for r in range(runs) for j in range(RUN_LEN) for s in range(PAST + 1)]
    h, w = INPUT
    return {
        "frames": (torch.randn(u, 3, h, w, generator=g), torch.tensor(idx), BATCH, PAST + 1),
        "masks": ((torch.rand(u, 1, h, w, generator=g) < 0.2).float(), torch.tensor(idx), BATCH, PAST + 1),
        "heatmaps": torch.rand(BATCH, PAST, h, w, generator=g),
        "people": (torch.rand(BATCH, 1, h, w, generator=g) < 0.1).float(),
        "gaze": torch.rand(BATCH, 2, generator=g),
        "valid": torch.ones(BATCH),
        "waypoints": torch.randn(BATCH, FUTURE, 2, generator=g),
    }


def frozen(m):
    m.eval()
    for q in m.parameters():
        q.requires_grad_(False)
    return m


def median_time(fn, reps, warmup):
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts) * 1e3, ts


def train_benches(p, reps, profile):
    b = synthetic_batch()
    gp, mp, vint, vint_pooled = GazePredictor(p), MotionPlanner(p), MotionPlanner(p, masks=False), Vint(p)
    counts = {"gaze_predictor": count(gp), "motion_planner": count(mp), "vint": count(vint),
              "vint_pooled": count(vint_pooled)}
    partner_g, partner_m = frozen(GazePredictor(p)), frozen(MotionPlanner(p))

    def vint_loss():
        return planner_loss(vint(b["frames"])[0], b["waypoints"], None, 0.0)

    def vint_pooled_loss():
        return planner_loss(vint_pooled(b["frames"]), b["waypoints"], None, 0.0)

    def planner_loss_fn():
        wp, a_act = mp(b["frames"], b["masks"])
        with torch.no_grad():
            _, a_gaze = partner_g(b["frames"], b["heatmaps"], b["people"])
        return planner_loss(wp, b["waypoints"], (a_gaze, a_act), BETA)

    def gaze_loss_fn():
        g_hat, a_gaze = gp(b["frames"], b["heatmaps"], b["people"])
        with torch.no_grad():
            _, a_act = partner_m(b["frames"], b["masks"])
        return gaze_loss(g_hat, b["gaze"], b["valid"], (a_act, a_gaze), ALPHA)

    out, prof = {}, {}
    setups = [("vint_pooled", vint_pooled, vint_pooled_loss), ("vint", vint, vint_loss), ("planner_beta", mp, planner_loss_fn),
              ("gaze_alpha", gp, gaze_loss_fn)]
    for name, model, loss_fn in setups:
        model.train()
        opt = torch.optim.AdamW(model.parameters(), lr=1e-4)  # betas (0.9, 0.999), eps 1e-8, wd 0.01
        parts = {"forward": [], "backward": [], "clip": [], "optim": []}

        def step():
            t0 = time.perf_counter()
            opt.zero_grad(set_to_none=True)
            loss, task = loss_fn()
            loss.item(), task.item()  # the Rust trainer reads its losses too
            t1 = time.perf_counter()
            loss.backward()
            t2 = time.perf_counter()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            t3 = time.perf_counter()
            opt.step()
            t4 = time.perf_counter()
            for k, a, z in [("forward", t0, t1), ("backward", t1, t2), ("clip", t2, t3), ("optim", t3, t4)]:
                parts[k].append((z - a) * 1e3)

        ms, ts = median_time(step, reps, warmup=1)
        out[f"train_step/{p.name}/{name}"] = ms
        if profile:
            prof[f"train_step/{p.name}/{name}"] = {k: statistics.median(v[1:]) for k, v in parts.items()}
    return out, counts, prof


def rect_mask(x0, x1, y0, y1):
    w, h = CAMERA
    m = np.zeros((h, w), bool)
    m[y0:min(y1, h), x0:min(x1, w)] = True
    return m


def synthetic_instances(t):
    """As gazenav_train::deploy::synthetic_instances: (track id or None, mask) pairs."""
    w, h = CAMERA
    if t % 3 == 2:
        return []
    x = t % (w // 4)
    return [(1, rect_mask(0, w, 0, h)), (2, rect_mask(x, x + w // 8, h // 4, h // 2)),
            (3, rect_mask(w * 4 // 5, w * 19 // 20, h * 3 // 5, h)), (None, rect_mask(w - w // 10, w, 0, h // 5))]


class Matcher:
    """Semantic Saliency Matching (gazenav_train::saliency): hit, or hit within τ and visible."""

    def __init__(self):
        self.last_hit = {}

    def step(self, t, instances, gaze):
        w, h = CAMERA
        ids, union = set(), np.zeros((h, w), bool)
        for tid, m in instances:
            hit = gaze is not None and 0 <= gaze[0] < 1 and 0 <= gaze[1] < 1 and m[min(int(gaze[1] * h), h - 1), min(int(gaze[0] * w), w - 1)]
            rem = tid is not None and tid in self.last_hit and self.last_hit[tid] < t and t - self.last_hit[tid] <= TAU
            if hit and tid is not None:
                self.last_hit[tid] = t
            if hit or rem:
                if tid is not None:
                    ids.add(tid)
                union |= m
        self.last_hit = {k: s for k, s in self.last_hit.items() if t - min(s, t) <= TAU}
        return ids, resize_nearest(union)


def resize_nearest(m):
    """A camera-size boolean mask → the model input (nearest, as gazenav_train::dataset::resize_mask)."""
    h, w = m.shape
    oh, ow = INPUT
    ys = np.minimum(((np.arange(oh) + 0.5) * h / oh).astype(int), h - 1)
    xs = np.minimum(((np.arange(ow) + 0.5) * w / ow).astype(int), w - 1)
    return m[np.ix_(ys, xs)].astype(np.float32)


def people_mask(instances):
    """Union of the instance masks at the model input, [1, 1, H, W] (the Gaze Predictor's pedestrians)."""
    w, h = CAMERA
    union = np.zeros((h, w), bool)
    for _, m in instances:
        union |= m
    return torch.from_numpy(resize_nearest(union))[None, None]


def heatmap(g):
    h, w = INPUT
    if g is None:
        return np.zeros((h, w), np.float32)
    px, py = g[0] * w, g[1] * h
    ys, xs = np.mgrid[0:h, 0:w]
    m = np.exp(-0.5 * ((xs + 0.5 - px) ** 2 + (ys + 0.5 - py) ** 2) / SIGMA ** 2)
    m[np.abs(xs + 0.5 - px) > 4 * SIGMA + 1] = 0
    m[np.abs(ys + 0.5 - py) > 4 * SIGMA + 1] = 0
    return (m / m.max() if m.max() > 0 else m).astype(np.float32)


class Pipeline:
    """The deployed control step (batch 1), as gazenav_train::deploy::Pipeline."""

    def __init__(self, gp, mp, cached):
        self.gp, self.mp, self.cached = gp.eval(), mp.eval(), cached
        self.t, self.matcher = 0, Matcher()
        self.tok = deque(maxlen=PAST + 1)
        self.raw = deque(maxlen=PAST + 1)
        self.empty_mask = None
        with torch.no_grad():
            e = self.gaze_token(None)
        self.gaze_tok = deque([e] * PAST, maxlen=PAST)
        self.past_gaze = deque([None] * PAST, maxlen=PAST)

    def gaze_token(self, g):
        hm = torch.from_numpy(heatmap(g))[None, None]
        point, valid = history_anchor(hm)  # the centroid as history_anchor takes it: cached = uncached
        return self.gp.heatmaps(hm), history_features(hm, self.gp.p.grid), point if valid[0] > 0.5 else None

    def anchor(self):
        newest = next((t[2] for t in reversed(self.gaze_tok) if t[2] is not None), None)
        if newest is None:
            return torch.full((1, 2), 0.5), torch.zeros(1)
        return newest, torch.ones(1)

    @staticmethod
    def one(tok, img):
        return tok(img, torch.tensor([0]), 1, 1)

    @torch.no_grad()
    def step(self, frame, instances):
        return self._cached(frame, instances) if self.cached else self._uncached(frame, instances)

    def _cached(self, frame, instances):
        gf, gpt = self.one(self.gp.frames, frame)
        full = len(self.tok) + 1 >= PAST + 1
        gaze = None
        if full:
            glob = torch.cat([s[0] for s in list(self.tok)[-PAST:]] + [gf], 1)
            people = self.gp.coverage(people_mask(instances))
            g, _ = self.gp.from_tokens(glob, gpt, torch.cat([t[0] for t in self.gaze_tok], 1), torch.cat([t[1] for t in self.gaze_tok], 2),
                                       self.anchor(), people)
            gaze = g[0].tolist()
        ids, mask = self.matcher.step(self.t, instances, gaze)
        pf, ppt = self.one(self.mp.frames, frame)
        if not mask.any():
            if self.empty_mask is None:
                self.empty_mask = self.one(self.mp.masks, torch.zeros(1, 1, *INPUT))
            mf, mpt = self.empty_mask
        else:
            mf, mpt = self.one(self.mp.masks, torch.from_numpy(mask)[None, None])
        self.tok.append((gf, pf, mf))
        wp = None
        if full:
            fg = torch.cat([s[1] for s in self.tok], 1)
            mg = torch.cat([s[2] for s in self.tok], 1)
            cov = self.mp.coverage(torch.from_numpy(mask)[None, None])
            wp = self.mp.from_tokens(fg, ppt, mg, mpt, cov)[0][0].tolist()
        self.gaze_tok.append(self.gaze_token(gaze))
        self.t += 1
        return gaze, ids, wp

    def _uncached(self, frame, instances):
        self.raw.append([frame, None])
        full = len(self.raw) == PAST + 1
        gaze, idx = None, torch.arange(PAST + 1)
        if full:
            fb = (torch.cat([r[0] for r in self.raw]), idx, 1, PAST + 1)
            hm = torch.from_numpy(np.stack([heatmap(g) for g in self.past_gaze]))[None]
            gaze = self.gp(fb, hm, people_mask(instances))[0][0].tolist()
        ids, mask = self.matcher.step(self.t, instances, gaze)
        self.raw[-1][1] = torch.from_numpy(mask)[None, None]
        wp = None
        if full:
            mb = (torch.cat([r[1] for r in self.raw]), idx, 1, PAST + 1)
            wp = self.mp(fb, mb)[0][0].tolist()
        self.past_gaze.append(gaze)
        self.t += 1
        return gaze, ids, wp


def control_benches(p, reps):
    torch.manual_seed(1)
    gp, mp = GazePredictor(p), MotionPlanner(p)
    out = {}
    frames = [torch.randn(1, 3, *INPUT) for _ in range(3)]
    for cached in (True, False):
        pipe = Pipeline(gp, mp, cached)
        for _ in range(PAST + 1):  # fill the window
            pipe.step(frames[pipe.t % 3], synthetic_instances(pipe.t))

        def step():
            # Steps with t mod 3 = 2 have an empty mask; time the others (a mask to encode), as
            # the Rust bench does.
            while pipe.t % 3 == 2:
                pipe.step(frames[pipe.t % 3], synthetic_instances(pipe.t))
            pipe.step(frames[pipe.t % 3], synthetic_instances(pipe.t))

        ms, _ = median_time(step, reps, warmup=2)
        out[f"control_step/{p.name}/{'cached' if cached else 'uncached'}"] = ms
    m = Matcher()
    inst = synthetic_instances(0)
    out["ssm/synthetic"], _ = median_time(lambda: m.step(0, inst, [0.5, 0.5]), 50, 5)
    return out


def check_params(binary, presets):
    """Stops unless every model's parameter count equals Burn's (the bench's profile line
    `params PRESET: name count name count …`)."""
    env = dict(os.environ, GAZENAV_BENCH_PROFILE="1")
    out = subprocess.run([binary, "--bench", "ssm"], env=env, capture_output=True, text=True, check=True).stdout
    burn = {}
    for line in out.splitlines():
        if line.startswith("params "):
            head, rest = line[len("params "):].split(":", 1)
            words = rest.split()
            burn[head] = {k: int(v) for k, v in zip(words[::2], words[1::2])}
    bad = []
    for name in presets:
        p = Preset(name)
        ours = {"gaze_predictor": count(GazePredictor(p)), "motion_planner": count(MotionPlanner(p)),
                "vint": count(MotionPlanner(p, masks=False)), "vint_pooled": count(Vint(p))}
        if name not in burn:
            bad.append(f"{name}: no 'params {name}:' line from {binary}")
            continue
        bad += [f"{name}/{k}: twin {v}, Burn {burn[name].get(k)}" for k, v in ours.items() if burn[name].get(k) != v]
    if bad:
        raise SystemExit("parameter counts differ from Burn's:\n  " + "\n  ".join(bad))
    print(f"parameter counts equal Burn's ({', '.join(presets)})", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", default="tiny,paper")
    ap.add_argument("--reps", type=int, default=5, help="timed training steps (control steps: 4×)")
    ap.add_argument("--profile", action="store_true", help="forward/backward/clip/optimiser split")
    ap.add_argument("--only", default="train,control")
    ap.add_argument("--threads", type=int, default=2, help="torch threads (2: the 2-core machines)")
    ap.add_argument("--out")
    ap.add_argument("--burn-bench", help="Burn's speed bench binary: check the parameter counts first")
    a = ap.parse_args()
    if a.burn_bench:
        check_params(a.burn_bench, a.presets.split(","))
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    res = {"torch": torch.__version__, "torchvision": torchvision.__version__, "python": platform.python_version(),
           "threads": torch.get_num_threads(), "load_before": os.getloadavg(), "ms": {}, "params": {}, "profile": {}}
    for name in a.presets.split(","):
        p = Preset(name)
        if "train" in a.only:
            ms, counts, prof = train_benches(p, a.reps, a.profile)
            res["ms"].update(ms)
            res["params"][name] = counts
            res["profile"].update(prof)
        if "control" in a.only:
            res["ms"].update(control_benches(p, 4 * a.reps))
    res["load_after"] = os.getloadavg()
    s = json.dumps(res, indent=1)
    print(s)
    if a.out:
        with open(a.out, "w") as f:
            f.write(s + "\n")


if __name__ == "__main__":
    main()
