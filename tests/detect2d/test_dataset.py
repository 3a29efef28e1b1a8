import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from roadside.config.detect2d import Detect2DConfig
from roadside.detect2d.dataset import build_yolo_view, parse_sample_name, read_objects
from roadside.kitti.dataset import KittiDataset
from roadside.kitti.errors import KittiFormatError
from roadside.kitti.labels import KittiLabels, write_labels
from tests.detect2d.fixtures import write_tiny_dataset


@pytest.fixture()
def dataset(tmp_path) -> Path:
    return write_tiny_dataset(tmp_path / "ds", {"train": 3, "val": 1, "test": 1}, cameras=4, width=128, height=96)


def _read_rows(path: Path) -> np.ndarray:
    return np.array([[float(v) for v in line.split()] for line in path.read_text().splitlines()]).reshape(-1, 5)


def test_label_lines_are_normalised_boxes_of_each_camera(dataset, tmp_path):
    view = build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")
    ds = KittiDataset(dataset)
    assert view.images == {"train": 12, "val": 4, "test": 4}
    for split in ("train", "val", "test"):
        for frame_id in ds.frame_ids(split):
            for k in range(4):
                rows = _read_rows(view.label_dir(split) / f"{k}_{frame_id}.txt")
                gt = ds.labels(frame_id, k)
                b = gt.bbox
                expect = np.stack([(b[:, 0] + b[:, 2]) / 256, (b[:, 1] + b[:, 3]) / 192,
                                   (b[:, 2] - b[:, 0]) / 128, (b[:, 3] - b[:, 1]) / 96], -1)
                np.testing.assert_allclose(rows[:, 1:], expect, atol=1e-6)
                assert (rows[:, 0] == 0).all()
                assert ((rows[:, 1:] >= 0) & (rows[:, 1:] <= 1)).all()
    data = yaml.safe_load(view.data_yaml.read_text())
    assert data["names"] == {0: "vehicle"} and data["train"] == "images/train" and Path(data["path"]) == view.root


def test_images_are_links_not_copies(dataset, tmp_path):
    view = build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")
    files = sorted(view.image_dir("train").iterdir())
    assert len(files) == 12
    for f in files:
        camera, frame_id = parse_sample_name(f.stem)
        source = dataset / "training" / f"image_{camera}" / f"{frame_id}.png"
        assert f.is_symlink() and os.path.samefile(f, source)
    assert not [p for p in view.root.rglob("*.png") if not p.is_symlink()]


def test_ultralytics_finds_each_label_file(dataset, tmp_path):
    from roadside.detect2d import offline

    offline.setup()
    from ultralytics.data.utils import img2label_paths

    view = build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")
    images = sorted(str(p) for p in view.image_dir("val").iterdir())
    for label in img2label_paths(images):
        assert Path(label).is_file() and Path(label).parent == view.label_dir("val")


def test_multi_class_ids_and_kitti_types_kept(dataset, tmp_path):
    cfg = Detect2DConfig(single_class=False)
    view = build_yolo_view(dataset, cfg, tmp_path / "view")
    objects = read_objects(view)
    assert len(objects) == sum(view.objects.values()) > 0
    for obj in objects:
        assert int(obj["class_id"]) == cfg.class_names.index(obj["kitti_type"])
        line = (view.label_dir(obj["split"]) / f"{obj['image']}.txt").read_text().splitlines()[int(obj["line"])]
        assert int(line.split()[0]) == int(obj["class_id"])
    single = read_objects(build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view1"))
    assert {o["kitti_type"] for o in single} == {o["kitti_type"] for o in objects}
    assert {o["class_id"] for o in single} == {"0"}


def test_clipping_dontcare_and_degenerate_boxes(dataset, tmp_path):
    labels = KittiLabels(type=np.array(["Car", "DontCare", "Bus"]), truncated=np.array([0.3, 0, 0]),
                         occluded=np.zeros(3, np.int64), alpha=np.zeros(3),
                         bbox=np.array([[100.0, 50.0, 140.0, 110.0], [0, 0, 10, 10], [5.0, 5.0, 5.5, 30.0]]),
                         dimensions=np.ones((3, 3)), location=np.zeros((3, 3)), rotation_y=np.zeros(3))
    write_labels(dataset / "training" / "label_1" / "000003.txt", labels)  # frame 000003 is val
    view = build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")
    rows = _read_rows(view.label_dir("val") / "1_000003.txt")
    np.testing.assert_allclose(rows, [[0, 114 / 128, 73 / 96, 28 / 128, 46 / 96]], atol=1e-6)
    import json

    info = json.loads((view.root / "view.json").read_text())
    assert info["skipped"] == {"not_a_learned_type": 1, "degenerate_box": 1}


def test_view_is_reused_until_labels_change(dataset, tmp_path):
    cfg = Detect2DConfig(cameras=(0, 2))
    view = build_yolo_view(dataset, cfg, tmp_path / "view")
    assert view.images["train"] == 6
    stamp = (view.root / "view.json").stat().st_mtime_ns
    assert (build_yolo_view(dataset, cfg, tmp_path / "view").root / "view.json").stat().st_mtime_ns == stamp
    label = dataset / "training" / "label_0" / "000000.txt"
    label.write_text(label.read_text().splitlines()[0] + "\n")
    again = build_yolo_view(dataset, cfg, tmp_path / "view")
    assert len(_read_rows(again.label_dir("train") / "0_000000.txt")) == 1
    other = build_yolo_view(dataset, dataclasses.replace(cfg, cameras=(1,)), tmp_path / "view")
    assert other.images["train"] == 3 and not list(tmp_path.glob(".view.*"))


def test_bad_input_names_the_file(dataset, tmp_path):
    bad = dataset / "training" / "label_2" / "000001.txt"
    bad.write_text("Car 0 0 0 0 0 10 10 1 1\n")
    with pytest.raises(KittiFormatError, match=r"label_2/000001\.txt:1: expected 15 columns"):
        build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")
    assert not (tmp_path / "view").exists() and not list(tmp_path.glob(".view*"))
    (dataset / "ImageSets" / "val.txt").unlink()
    with pytest.raises(KittiFormatError, match=r"val\.txt: split file does not exist"):
        build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")


def test_missing_image(dataset, tmp_path):
    (dataset / "training" / "image_3" / "000000.png").unlink()
    with pytest.raises(KittiFormatError, match=r"image_3/000000\.png: missing frame 000000 of camera 3"):
        build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")


def test_frame_steps_thin_train_and_val_but_never_test(dataset, tmp_path):
    from roadside.config.detect2d import Train2DConfig
    from roadside.detect2d.dataset import default_view_dir

    cfg = Detect2DConfig(train=Train2DConfig(frame_step=2, val_frame_step=1))
    view = build_yolo_view(dataset, cfg, tmp_path / "view")
    ds = KittiDataset(dataset)
    kept = ds.frame_ids("train")[::2]
    assert view.images == {"train": 4 * len(kept), "val": 4, "test": 4}
    assert sorted({parse_sample_name(p.stem)[1] for p in view.image_dir("train").iterdir()}) == kept
    assert view.fingerprint != build_yolo_view(dataset, Detect2DConfig(), tmp_path / "v1").fingerprint
    assert default_view_dir(dataset, cfg).name.endswith("-s2x1")
    assert default_view_dir(dataset, Detect2DConfig()).name.endswith("-c0123")


def test_view_summary_counts_per_split_and_type(dataset, tmp_path):
    from roadside.detect2d.dataset import view_summary

    view = build_yolo_view(dataset, Detect2DConfig(), tmp_path / "view")
    rows = {r["split"]: r for r in view_summary(view)}
    assert set(rows) == {"train", "val", "test"}
    for split, r in rows.items():
        assert r["images"] == view.images[split] and r["objects"] == view.objects[split]
        assert sum(r.get(t, 0) for t in ("Car", "Van", "Truck", "Bus")) == r["objects"]
        assert r["images_without_vehicles"] == 0  # the tiny images have 1-3 vehicles each
