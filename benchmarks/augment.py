"""Augmentation throughput on one core: 640x480 RGB in, 224x224 out, samples per second.

Target: >= 5x the ResNet18 training throughput on this machine (~18 images/s at 224 px, see
MEASURED.md), i.e. >= 90 samples/s, so that augmentation never starves training.

Usage: python benchmarks/augment.py [--data DIR] [--split S] [--n N] [--size S]
(default data: the real demo set; synthetic images if it is absent).
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
import torch

from rgb2dmp.learned.augment import Augmentation
from rgb2dmp.learned.dataset import DemoDataset
from rgb2dmp.learned.preprocess import center_crop_resize
from rgb2dmp.system.sample_sets import default_real_data_root

TRAINING_IMAGES_PER_S = 18.0  # ResNet18, 224 px, batch 32, MEASURED.md


def _rate(fn, n: int) -> float:
    fn(0)  # warm-up
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return n / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(default_real_data_root()))
    parser.add_argument("--split", default="train")
    parser.add_argument("--n", type=int, default=500, help="samples timed per figure")
    parser.add_argument("--size", type=int, default=224, help="network input side (px)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    cv2.setNumThreads(1)

    aug = Augmentation()
    try:
        ds = DemoDataset(args.data, args.split, input_size=args.size, augmentation=aug)
        images = [s.image for s in ds.samples]
        paths = [s.path_px for s in ds.samples]
        source = f"{args.data}/{args.split} ({len(images)} samples)"
    except ValueError:
        ds = None
        rng = np.random.default_rng(0)
        images = [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(8)]
        s = np.linspace(0, 1, 100)
        paths = [np.stack([300 + 100 * s, 150 + 200 * s], axis=1)] * 8
        source = "synthetic images (real set not found)"

    def augment(i):
        k = i % len(images)
        aug(
            images[k],
            paths[k],
            np.random.default_rng([0, i]),
            multi_target=False,
            output_size=args.size,
        )

    def crop_only(i):
        center_crop_resize(images[i % len(images)], args.size)

    print(
        f"data: {source}; 1 thread; {images[0].shape[1]}x{images[0].shape[0]} -> "
        f"{args.size}x{args.size}; {args.n} samples per figure"
    )
    full = _rate(augment, args.n)
    print(f"Augmentation (paper defaults):         {full:8.1f} samples/s")
    print(f"centre crop + resize only (reference): {_rate(crop_only, args.n):8.1f} samples/s")
    if ds is not None:
        item = _rate(lambda i: ds[i % len(ds)], args.n)
        print(f"DemoDataset.__getitem__ (augmented):   {item:8.1f} samples/s")
    ratio = full / TRAINING_IMAGES_PER_S
    verdict = "OK" if ratio >= 5.0 else "TOO SLOW"
    print(
        f"vs ResNet18 training ({TRAINING_IMAGES_PER_S:.0f} img/s at 224): {ratio:.1f}x "
        f"(target >= 5x): {verdict}"
    )


if __name__ == "__main__":
    main()
