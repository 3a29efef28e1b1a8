"""The exporter end to end on a tiny run of the real stack (SUMO, pyrender, open3d)."""

import hashlib
import json
from dataclasses import replace

import numpy as np
import pytest

from roadside.config import load_profile
from roadside.dataset.manifest import ExportError
from roadside.dataset.simulate import frames_per_scenario, simulate
from roadside.kitti.dataset import KittiDataset

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def profile():
    p = load_profile("smoke")
    return replace(p, dataset=replace(p.dataset, warmup_s=60.0))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, profile):
    out = tmp_path_factory.mktemp("ds") / "a"
    simulate(profile, out, frames=4, seed=3, workers=2, progress=False)
    return out


def _digest(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted((folder / "training").rglob("*")) if p.is_file()}


def test_layout_and_manifest(dataset):
    ds = KittiDataset(dataset)
    ids = ds.frame_ids("train") + ds.frame_ids("val") + ds.frame_ids("test")
    assert sorted(ids) == ["000000", "000001", "000002", "000003"]
    assert ds.frame_ids("test") == ["000003"]  # whole scenarios per split: scenario 2 is the test one
    manifest = ds.manifest()
    assert manifest["seed"] == 3 and manifest["frames"] == 4 and manifest["profile"]["name"] == "smoke"
    assert {"numpy", "open3d", "pyrender", "eclipse-sumo"} <= set(manifest["versions"])
    for rel, digest in manifest["sha256"].items():
        assert hashlib.sha256((dataset / rel).read_bytes()).hexdigest() == digest
    assert any(rel.startswith("training/velodyne/") for rel in manifest["sha256"])
    for fid in ids:
        assert ds.image(fid, 2).shape == (480, 640, 3)
        pts = ds.points(fid)
        assert pts.shape[1] == 4 and 10_000 < len(pts) <= 25_000
        assert np.percentile(pts[:, 2], 5) == pytest.approx(-3.17, abs=0.1)  # the road, 3.17 m below
        calib = ds.calib(fid)
        velo, meta = ds.labels(fid, "velo"), ds.meta(fid)
        assert len(velo) == len(meta.track_id) == len(meta.num_lidar_points)
        assert np.all(meta.distance_m <= 100.0)
        for k in range(4):
            cam = ds.labels(fid, k)
            assert len(cam) == len(meta.camera_rows[k])
            assert np.all((cam.bbox[:, 0] >= 0) & (cam.bbox[:, 2] <= 640) & (cam.bbox[:, 3] <= 480))
            rows = meta.camera_rows[k]
            inside = rows >= 0
            np.testing.assert_allclose(cam.location[inside], velo.location[rows[inside]], atol=1e-6)
            # the 2D box contains the projection of the 3D box centre (Eq. 1)
            centres = cam.lidar_boxes(calib.Tr_velo_to_cam)[:, :3]
            uv, depth = calib.lidar_to_image(centres, k)
            ok = (depth > 2) & (cam.truncated < 0.3)
            assert np.all((uv[ok, 0] >= cam.bbox[ok, 0] - 1) & (uv[ok, 0] <= cam.bbox[ok, 2] + 1))


def test_same_seed_same_bytes_and_resume(dataset, profile, tmp_path):
    again = tmp_path / "b"
    simulate(profile, again, frames=4, seed=3, workers=1, progress=False)
    assert _digest(again) == _digest(dataset)
    # an interrupted run: some frames half written, one not started, a stray temporary file
    (again / "training" / "meta" / "000001.json").unlink()
    (again / "training" / "image_3" / "000001.png").unlink()
    for p in (again / "training").glob("*/000002.*"):
        p.unlink()
    (again / "training" / "velodyne" / ".000001.bin.tmp123").write_bytes(b"partial")
    simulate(profile, again, frames=4, seed=3, workers=2, progress=False)
    digest = _digest(again)
    digest.pop("training/velodyne/.000001.bin.tmp123", None)
    assert digest == _digest(dataset)
    assert json.loads((again / "manifest.json").read_text())["sha256"] == json.loads(
        (dataset / "manifest.json").read_text())["sha256"]


@pytest.mark.xdist_group("ray")  # on the worker of the other Ray tests (tests/study/test_placement.py)
def test_ray_writes_the_same_bytes_as_the_pool(dataset, profile, tmp_path):
    on_ray = tmp_path / "ray"
    simulate(profile, on_ray, frames=4, seed=3, workers=1, progress=False, executor="ray")
    assert _digest(on_ray) == _digest(dataset)
    assert json.loads((on_ray / "manifest.json").read_text())["sha256"] == json.loads(
        (dataset / "manifest.json").read_text())["sha256"]


def test_refuses_a_folder_of_another_dataset_and_bad_arguments(dataset, profile, tmp_path):
    with pytest.raises(ExportError, match="another configuration"):
        simulate(profile, dataset, frames=5, seed=3, progress=False)
    with pytest.raises(ExportError, match="frames must be at least 1"):
        simulate(profile, tmp_path / "c", frames=0, seed=3, progress=False)
    with pytest.raises(ExportError, match="--executor"):
        simulate(profile, tmp_path / "c", frames=1, seed=3, progress=False, executor="dask")
    with pytest.raises(ExportError, match="--address"):
        simulate(profile, tmp_path / "c", frames=1, seed=3, progress=False, address="auto")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ExportError, match="cannot write"):
        simulate(profile, blocker / "sub", frames=1, seed=3, progress=False)


def test_frames_spread_over_scenarios():
    assert frames_per_scenario(10, 3) == [4, 3, 3]
    assert sum(frames_per_scenario(1200, 12)) == 1200
