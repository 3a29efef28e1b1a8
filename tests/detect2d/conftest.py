from pathlib import Path

import pytest

from roadside.config.detect2d import Detect2DConfig, Infer2DConfig, Train2DConfig
from tests.detect2d.fixtures import write_tiny_dataset

#: A detector configuration small enough to train in seconds on the tiny synthetic images.
TINY = Detect2DConfig(model="yolov5n",
                      train=Train2DConfig(imgsz=64, epochs=2, batch=8, workers=0, device="cpu", warmup_epochs=0,
                                        close_mosaic=0, patience=10),
                      infer=Infer2DConfig(imgsz=128, conf=0.001))


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """6 train, 2 val, 2 test frames of four 128x96 synthetic camera images."""
    return write_tiny_dataset(tmp_path_factory.mktemp("kitti") / "tiny", {"train": 6, "val": 2, "test": 2})


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory, tiny_dataset):
    """A finished two-epoch training run of :data:`TINY` on :func:`tiny_dataset` (shared by the slow tests)."""
    from roadside.detect2d.train import train

    base = tmp_path_factory.mktemp("run")
    return train(TINY, tiny_dataset, base / "run", view_dir=base / "view")
