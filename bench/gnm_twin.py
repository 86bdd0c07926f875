#!/usr/bin/env python3
"""PyTorch twin of gazenav's GNM (crates/models/src/gnm.rs) and MobileNetV2, run by hand (needs
torch and torchvision, bench/requirements.txt).

  --keys FILE     write `name d0,d1,...` for every tensor of torchvision's mobilenet_v2 state dict
                  (committed as crates/models/tests/data/torchvision_mobilenet_v2.txt)
  --params FILE   write the trainable-parameter counts of the twins as JSON (committed as
                  crates/models/tests/data/gnm_twin_params.json; the Rust tests compare with it)
  --time          time a training step (AdamW, batch 64, MSE) of each twin on the CPU

The twins, as the Gaze2Nav authors' `gnm_model` (Polluxiaga/CRUEL, read in
../shared/designs/gaze2nav-authors-code.md): torchvision MobileNetV2 features whose stem conv
takes the T+1 = 6 context frames stacked along channels (18), global average pooling, MLP
1280 -> 512 -> 256 -> 32 -> 2k (ReLU between), cumulative sum. `tiny` is gazenav's small
MobileNetV2 (rows t,c,n,s = 1,16,1,1 / 4,24,1,2 / 4,32,2,2 / 4,64,1,2, stem 16, head 128) built
from torchvision's own InvertedResidual and Conv2dNormActivation blocks, MLP 128 -> 128 -> 64 ->
32 -> 2k. `+cgl` adds the 1x1-conv attention head (head channels -> 1).
"""
import argparse
import json
import time

import torch
from torch import nn
import torchvision
from torchvision.models.mobilenetv2 import InvertedResidual
from torchvision.ops.misc import Conv2dNormActivation

PAST, FUTURE = 5, 2


def small_features(in_ch):
    layers = [Conv2dNormActivation(in_ch, 16, stride=2, norm_layer=nn.BatchNorm2d, activation_layer=nn.ReLU6)]
    c_in = 16
    for t, c, n, s in [(1, 16, 1, 1), (4, 24, 1, 2), (4, 32, 2, 2), (4, 64, 1, 2)]:
        for i in range(n):
            layers.append(InvertedResidual(c_in, c, s if i == 0 else 1, expand_ratio=t, norm_layer=nn.BatchNorm2d))
            c_in = c
    layers.append(Conv2dNormActivation(c_in, 128, kernel_size=1, norm_layer=nn.BatchNorm2d, activation_layer=nn.ReLU6))
    return nn.Sequential(*layers), 128


def paper_features(in_ch):
    f = torchvision.models.mobilenet_v2().features
    f[0][0] = nn.Conv2d(in_ch, 32, 3, 2, 1, bias=False)
    return f, 1280


class Gnm(nn.Module):
    def __init__(self, preset, cgl=False):
        super().__init__()
        in_ch = 3 * (PAST + 1)
        self.features, c = (small_features if preset == "tiny" else paper_features)(in_ch)
        hidden = [128, 64, 32] if preset == "tiny" else [512, 256, 32]
        widths = [c] + hidden + [2 * FUTURE]
        mlp = []
        for i in range(len(widths) - 1):
            mlp.append(nn.Linear(widths[i], widths[i + 1]))
            if i + 2 < len(widths):
                mlp.append(nn.ReLU())
        self.head = nn.Sequential(*mlp)
        self.attention = nn.Conv2d(c, 1, 1) if cgl else None

    def forward(self, x):
        m = self.features(x)
        d = self.head(m.mean(dim=(2, 3)))
        return d.view(-1, FUTURE, 2).cumsum(1)


def count(m):
    return sum(p.numel() for p in m.parameters())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--keys")
    ap.add_argument("--params")
    ap.add_argument("--time", action="store_true")
    a = ap.parse_args()
    if a.keys:
        m = torchvision.models.mobilenet_v2()
        with open(a.keys, "w") as f:
            for k, v in m.state_dict().items():
                f.write(f"{k} {','.join(str(d) for d in v.shape) if v.dim() else ''}\n")
    counts = {
        "mobilenet_v2": count(torchvision.models.mobilenet_v2()),
        "gnm_tiny": count(Gnm("tiny")),
        "gnm_tiny_cgl": count(Gnm("tiny", cgl=True)),
        "gnm_paper": count(Gnm("paper")),
        "gnm_paper_cgl": count(Gnm("paper", cgl=True)),
    }
    print(json.dumps(counts, indent=2))
    if a.params:
        with open(a.params, "w") as f:
            json.dump(counts, f, indent=2)
            f.write("\n")
    if a.time:
        torch.manual_seed(0)
        for preset in ["tiny", "paper"]:
            m = Gnm(preset).train()
            opt = torch.optim.AdamW(m.parameters(), lr=1e-3)
            x = torch.randn(64, 3 * (PAST + 1), 64, 85)
            y = torch.randn(64, FUTURE, 2)
            for i in range(13):
                if i == 3:
                    t0 = time.perf_counter()
                opt.zero_grad()
                loss = nn.functional.mse_loss(m(x), y)
                loss.backward()
                opt.step()
            print(f"gnm {preset}: {(time.perf_counter() - t0) / 10 * 1000:.1f} ms per training step "
                  f"(batch 64, {torch.get_num_threads()} threads)")


if __name__ == "__main__":
    main()
