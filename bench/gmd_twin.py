#!/usr/bin/env python3
"""PyTorch twin of gazenav's gaze-modulated-dropout networks (crates/models/src/{pilotnet,gmd,
pix2pix}.rs), run by hand (needs torch, bench/requirements.txt).

  --params FILE   write the trainable-parameter counts of the twins as JSON (committed as
                  crates/models/tests/data/gmd_twin_params.json; the Rust tests compare with it)
  --time          time a training step of each twin on the CPU (PilotNet: batch 128, MSE, Adam;
                  Pix2Pix: batch 16, one D step then one G step, Adam 2e-4 / beta1 0.5)

PilotNet (Bojarski et al. 2016): conv 24/36/48 @5x5 s2, 64/64 @3x3 s1, FC 1152-100-50-10-1,
ReLU; gaze-modulated dropout (Liu et al. 2020, Eq. 1) after the conv1 and conv2 ReLUs, standard
(not inverted) dropout. Pix2Pix (Isola et al. 2017) as the reference implementation's
UnetGenerator / NLayerDiscriminator with BatchNorm (bias only where no norm follows), written
out here level by level exactly as gazenav's Burn version, so counts and shapes can be compared.
"""
import argparse
import json
import time

import torch
from torch import nn
import torch.nn.functional as F


def kp_from_map(g, dp):
    b = g.shape[0]
    flat = g.reshape(b, -1)
    mn, mx = flat.min(1, keepdim=True).values, flat.max(1, keepdim=True).values
    spread = mx - mn
    spread = torch.where(spread < 1e-6, torch.full_like(spread, float("inf")), spread)
    return ((flat - mn) / spread * dp + 1 - dp).reshape(g.shape)


def modulate(x, kp, training):
    if kp is None:
        return x
    kp = F.interpolate(kp, size=x.shape[-2:], mode="bilinear", align_corners=False)
    if training:
        return x * (torch.rand_like(x) < kp).float()
    return x * kp


class PilotNet(nn.Module):
    def __init__(self, in_ch=3):
        super().__init__()
        self.conv1 = nn.Conv2d(in_ch, 24, 5, 2)
        self.conv2 = nn.Conv2d(24, 36, 5, 2)
        self.conv3 = nn.Conv2d(36, 48, 5, 2)
        self.conv4 = nn.Conv2d(48, 64, 3)
        self.conv5 = nn.Conv2d(64, 64, 3)
        self.fc1, self.fc2, self.fc3, self.fc4 = (nn.Linear(1152, 100), nn.Linear(100, 50),
                                                  nn.Linear(50, 10), nn.Linear(10, 1))

    def forward(self, x, kp=None):
        x = modulate(F.relu(self.conv1(x)), kp, self.training)
        x = modulate(F.relu(self.conv2(x)), kp, self.training)
        x = F.relu(self.conv5(F.relu(self.conv4(F.relu(self.conv3(x))))))
        x = x.flatten(1)
        return self.fc4(F.relu(self.fc3(F.relu(self.fc2(F.relu(self.fc1(x)))))))


PRESETS = {
    "tiny": dict(input=(32, 96), widths=[32, 64, 128, 256], dropout_blocks=1, ndf=32, layers=3),
    "paper": dict(input=(256, 256), widths=[64, 128, 256, 512, 512, 512, 512, 512],
                  dropout_blocks=3, ndf=64, layers=5),
}


class Unet(nn.Module):
    def __init__(self, widths, dropout_blocks, in_ch=3, out_ch=1):
        super().__init__()
        n = len(widths)
        self.down = nn.ModuleList()
        for k in range(n):
            c_in = in_ch if k == 0 else widths[k - 1]
            norm = 0 < k < n - 1
            layers = [nn.Conv2d(c_in, widths[k], 4, 2, 1, bias=not norm)]
            if norm:
                layers.append(nn.BatchNorm2d(widths[k]))
            self.down.append(nn.Sequential(*layers))
        self.up = nn.ModuleList()
        for k in range(n):
            c_in = widths[k] if k == n - 1 else 2 * widths[k]
            c_out = out_ch if k == 0 else widths[k - 1]
            layers = [nn.ReLU(), nn.ConvTranspose2d(c_in, c_out, 4, 2, 1, bias=k == 0)]
            if k > 0:
                layers.append(nn.BatchNorm2d(c_out))
            if 0 < k < n - 1 and k + 1 + dropout_blocks >= n:
                layers.append(nn.Dropout(0.5))
            self.up.append(nn.Sequential(*layers))

    def forward(self, x):
        n = len(self.down)
        e = [self.down[0](x)]
        for k in range(1, n):
            e.append(self.down[k](F.leaky_relu(e[k - 1], 0.2)))
        out = self.up[n - 1](e.pop())
        for k in range(n - 2, 0, -1):
            out = self.up[k](torch.cat([e[k], out], 1))
        return torch.tanh(self.up[0](torch.cat([e[0], out], 1)))


class PatchD(nn.Module):
    def __init__(self, ndf, n_layers, in_ch=4):
        super().__init__()
        w = lambda n: ndf * 2 ** min(n, 3)
        layers = [nn.Conv2d(in_ch, ndf, 4, 2, 1), nn.LeakyReLU(0.2)]
        for n in range(1, n_layers + 1):
            s = 2 if n < n_layers else 1
            layers += [nn.Conv2d(w(n - 1), w(n), 4, s, 1, bias=False), nn.BatchNorm2d(w(n)), nn.LeakyReLU(0.2)]
        layers.append(nn.Conv2d(w(n_layers), 1, 4, 1, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, image, gaze):
        return self.net(torch.cat([image, gaze], 1))


def count(m):
    return sum(p.numel() for p in m.parameters())


def params():
    out = {"pilotnet_rgb": count(PilotNet(3)), "pilotnet_gaze_input": count(PilotNet(2))}
    for name, p in PRESETS.items():
        g, d = Unet(p["widths"], p["dropout_blocks"]), PatchD(p["ndf"], p["layers"])
        h, w = p["input"]
        x = torch.zeros(2, 3, h, w)
        y = g(x)
        out[f"pix2pix_{name}"] = {"generator": count(g), "discriminator": count(d),
                                  "patch": list(d(x, y).shape[-2:])}
    return out


def time_steps(reps=10):
    torch.manual_seed(0)
    res = {}
    net = PilotNet(3)
    opt = torch.optim.Adam(net.parameters(), 1e-4)
    x, y = torch.randn(128, 3, 66, 200), torch.randn(128, 1)
    kp = kp_from_map(torch.rand(128, 1, 66, 200), 0.7)
    for name, k in [("pilotnet_no_gaze", None), ("pilotnet_gaze_dropout", kp)]:
        ts = []
        for _ in range(reps + 2):
            t0 = time.perf_counter()
            loss = F.mse_loss(net(x, k), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            ts.append(time.perf_counter() - t0)
        res[name] = sorted(ts[2:])[len(ts[2:]) // 2]
    for name in ["tiny"] + (["paper"] if reps >= 10 else []):
        p = PRESETS[name]
        g, d = Unet(p["widths"], p["dropout_blocks"]), PatchD(p["ndf"], p["layers"])
        og = torch.optim.Adam(g.parameters(), 2e-4, betas=(0.5, 0.999))
        od = torch.optim.Adam(d.parameters(), 2e-4, betas=(0.5, 0.999))
        h, w = p["input"]
        x, t = torch.rand(16, 3, h, w) * 2 - 1, torch.rand(16, 1, h, w) * 2 - 1
        bce = nn.BCEWithLogitsLoss()
        ts = []
        for _ in range(min(reps, 3 if name == "paper" else reps) + 1):
            t0 = time.perf_counter()
            fake = g(x)
            real_l, fake_l = d(x, t), d(x, fake.detach())
            ld = 0.5 * (bce(real_l, torch.ones_like(real_l)) + bce(fake_l, torch.zeros_like(fake_l)))
            od.zero_grad()
            ld.backward()
            od.step()
            fl = d(x, fake)
            lg = bce(fl, torch.ones_like(fl)) + 100 * (fake - t).abs().mean()
            og.zero_grad()
            lg.backward()
            og.step()
            ts.append(time.perf_counter() - t0)
        res[f"pix2pix_{name}"] = sorted(ts[1:])[len(ts[1:]) // 2]
    return res


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--params")
    ap.add_argument("--time", action="store_true")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    if a.params:
        with open(a.params, "w") as f:
            json.dump(params(), f, indent=1)
            f.write("\n")
    if a.time:
        print(json.dumps({"torch": torch.__version__, "threads": a.threads,
                          "median_step_s": time_steps()}, indent=1))
