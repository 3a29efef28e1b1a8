import json

import numpy as np
import pytest

from roadside.config import RigConfig
from roadside.kitti.dataset import KittiDataset
from roadside.kitti.errors import KittiFormatError
from roadside.twin.truth import frame_truth

RIG = RigConfig()


def test_frame_truth_maps_camera_rows(synthetic_root):
    ds = KittiDataset(synthetic_root)
    fid = ds.frame_ids("test")[0]
    t = frame_truth(ds, fid, RIG)
    meta = ds.meta(fid)
    assert len(t) == len(ds.labels(fid, "velo"))
    for k in range(4):
        lab = ds.labels(fid, k)
        for row, g in enumerate(meta.camera_rows[k]):
            if g >= 0:
                assert t.camera_rows[k, g] == row
                np.testing.assert_allclose(t.camera_bbox[k, g], lab.bbox[row])
    np.testing.assert_allclose(t.distance_m(RIG), meta.distance_m, atol=1e-2)
    assert set(t.visibility()) <= {"both", "lidar_only", "camera_only", "neither"}


def test_frame_truth_names_the_meta_file_when_it_disagrees(synthetic_root, tmp_path):
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(synthetic_root, root)
    ds = KittiDataset(root)
    fid = ds.frame_ids("test")[0]
    path = root / "training" / "meta" / f"{fid}.json"
    meta = json.loads(path.read_text())
    meta["cameras"][1]["rows"] = meta["cameras"][1]["rows"] + [0]
    meta["cameras"][1]["track_id"] = meta["cameras"][1]["track_id"] + ["x"]
    meta["cameras"][1]["visible_fraction"] = meta["cameras"][1]["visible_fraction"] + [1.0]
    path.write_text(json.dumps(meta))
    with pytest.raises(KittiFormatError, match="camera 1") as err:
        frame_truth(ds, fid, RIG)
    assert str(path) in str(err.value)


def test_counted_is_seen_by_some_sensor(synthetic_root):
    ds = KittiDataset(synthetic_root)
    for fid in ds.frame_ids("train"):
        t = frame_truth(ds, fid, RIG)
        np.testing.assert_array_equal(t.counted, (t.lidar_points > 0) | (t.camera_rows >= 0).any(axis=0))
        assert np.all((t.visibility() == "neither") == ~t.counted)
