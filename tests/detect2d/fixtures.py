"""A tiny KITTI-layout dataset of synthetic camera images, written with the roadside.kitti writers.

Each image is a grey road with a few saturated rectangles ("vehicles"); ``label_K`` holds their
boxes (3D columns are plausible constants: the 2D detector does not read them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from roadside.kitti.labels import KittiLabels, write_labels

TYPES = ("Car", "Van", "Truck", "Bus")


def random_boxes(rng: np.random.Generator, width: int, height: int, n: int) -> np.ndarray:
    """``(n, 4)`` left top right bottom boxes, 15-45 % of the image size, inside the image."""
    w = rng.uniform(0.15, 0.45, n) * width
    h = rng.uniform(0.15, 0.45, n) * height
    left = rng.uniform(0, width - w)
    top = rng.uniform(0, height - h)
    return np.round(np.stack([left, top, left + w, top + h], -1), 2)


def write_tiny_dataset(root: Path, frames: dict[str, int], cameras: int = 4, width: int = 128, height: int = 96,
                       seed: int = 0) -> Path:
    """Write ``frames = {"train": 6, "val": 2, ...}`` frames of ``cameras`` images each under ``root``."""
    rng = np.random.default_rng(seed)
    training = root / "training"
    for k in range(cameras):
        (training / f"image_{k}").mkdir(parents=True, exist_ok=True)
        (training / f"label_{k}").mkdir(parents=True, exist_ok=True)
    (root / "ImageSets").mkdir(parents=True, exist_ok=True)
    index = 0
    for split, count in frames.items():
        ids = []
        for _ in range(count):
            frame_id = f"{index:06d}"
            index += 1
            ids.append(frame_id)
            for k in range(cameras):
                img = np.full((height, width, 3), 90, np.uint8)
                img[: height // 3] = (150, 180, 210)  # sky
                n = int(rng.integers(1, 4))
                boxes = random_boxes(rng, width, height, n)
                for b in boxes:
                    x0, y0, x1, y1 = np.round(b).astype(int)
                    img[y0:y1, x0:x1] = rng.integers(0, 60, 3) + np.array([190, 0, 0])[rng.permutation(3)]
                Image.fromarray(img).save(training / f"image_{k}" / f"{frame_id}.png")
                types = [TYPES[i] for i in rng.integers(0, 4, n)]
                labels = KittiLabels(type=np.array(types, dtype="<U16"), truncated=np.zeros(n),
                                     occluded=np.zeros(n, np.int64), alpha=np.zeros(n), bbox=boxes,
                                     dimensions=np.tile([1.5, 1.8, 4.2], (n, 1)),
                                     location=np.tile([0.0, 3.17, 20.0], (n, 1)), rotation_y=np.zeros(n))
                write_labels(training / f"label_{k}" / f"{frame_id}.txt", labels)
        (root / "ImageSets" / f"{split}.txt").write_text("".join(i + "\n" for i in ids))
    (root / "manifest.json").write_text('{"synthetic": true}\n')
    return root
