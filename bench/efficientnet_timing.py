#!/usr/bin/env python3
"""PyTorch twin of crates/models/examples/b0_timing.rs: eval-mode forward of torchvision
EfficientNet-B0 features + avgpool at 64×85 (2 threads, as the 2-core machines)."""
import time

import torch
import torchvision

torch.set_num_threads(2)
m = torchvision.models.efficientnet_b0().eval()
for batch, reps in [(1, 20), (64, 3)]:
    x = torch.randn(batch, 3, 64, 85)
    with torch.no_grad():
        m.avgpool(m.features(x))
        t = time.perf_counter()
        for _ in range(reps):
            m.avgpool(m.features(x))
    print(f"b0 batch {batch}: {(time.perf_counter() - t) * 1e3 / reps:.1f} ms / forward")
