#!/usr/bin/env python3
"""torchvision EfficientNet-B0 reference for gazenav-models (run by hand; needs torch, torchvision,
safetensors from pip).

  --keys FILE       write `name d0,d1,...` for every state-dict tensor (the committed list in
                    crates/models/tests/data/torchvision_efficientnet_b0.txt)
  --weights FILE    write the state dict as .safetensors under torchvision's names, loadable by
                    gazenav_models::torchvision::load_torchvision; with --imagenet the
                    IMAGENET1K_V1 weights (downloaded by torchvision), else seeded random
                    weights with perturbed BatchNorm statistics
  --parity DIR      write DIR/b0.safetensors (random weights as above), DIR/input.safetensors
                    (`x`, 2×3×64×85) and DIR/output.safetensors (`features` = model.features(x),
                    `logits`), in eval mode, for the ignored Rust parity test:
                    GAZENAV_TV_PARITY=DIR cargo test --release -p gazenav-models --test parity -- --ignored
Nothing this writes is committed except the key list.
"""
import argparse
import os

import torch
import torchvision
from safetensors.torch import save_file


def model(imagenet=False, seed=0):
    torch.manual_seed(seed)
    weights = "IMAGENET1K_V1" if imagenet else None
    m = torchvision.models.efficientnet_b0(weights=weights).eval()
    if not imagenet:
        # Fresh BN has mean 0 / var 1, gamma 1 / beta 0: perturb so the test sees them.
        with torch.no_grad():
            for mod in m.modules():
                if isinstance(mod, torch.nn.BatchNorm2d):
                    mod.weight.uniform_(0.5, 1.5)
                    mod.bias.uniform_(-0.2, 0.2)
                    mod.running_mean.uniform_(-0.2, 0.2)
                    mod.running_var.uniform_(0.5, 1.5)
    return m


def state(m):
    return {k: v.contiguous() for k, v in m.state_dict().items() if not k.endswith("num_batches_tracked")}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--keys")
    ap.add_argument("--weights")
    ap.add_argument("--imagenet", action="store_true")
    ap.add_argument("--parity")
    a = ap.parse_args()
    if a.keys:
        m = torchvision.models.efficientnet_b0()
        with open(a.keys, "w") as f:
            for k, v in m.state_dict().items():
                f.write(f"{k} {','.join(str(d) for d in v.shape) if v.dim() else ''}\n")
        print(sum(p.numel() for p in m.parameters()), "parameters")
    if a.weights:
        save_file(state(model(a.imagenet)), a.weights)
    if a.parity:
        os.makedirs(a.parity, exist_ok=True)
        m = model()
        # The raw state dict, num_batches_tracked (int64) included: the loader must skip them.
        save_file({k: v.contiguous() for k, v in m.state_dict().items()}, os.path.join(a.parity, "b0.safetensors"))
        torch.manual_seed(1)
        x = torch.randn(2, 3, 64, 85)
        with torch.no_grad():
            feats = m.features(x)
            logits = m(x)
        save_file({"x": x}, os.path.join(a.parity, "input.safetensors"))
        save_file({"features": feats.contiguous(), "logits": logits}, os.path.join(a.parity, "output.safetensors"))


if __name__ == "__main__":
    main()
