import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from PIL import Image

from roadside.config import RigConfig, TrafficConfig
from roadside.fusion.config import FusionConfig
from roadside.fusion.detections import CameraDetections, FrameDetections, LidarDetections
from roadside.fusion.fuse import fuse_frame
from roadside.fusion.sensors import SensorGeometry
from roadside.kitti.dataset import KittiDataset
from roadside.sim.network import build_network
from roadside.twin.animate import animate_twin, longest_run
from roadside.twin.cases import choose_figure5_frame, find_cases
from roadside.twin.synthetic import pseudo_detections
from roadside.twin.truth import frame_truth
from roadside.twin.views import BevBackground, crop_window, lidar_centres_in_image, save_figure_5, save_figure_6

RIG = RigConfig()


@pytest.fixture(scope="module")
def frames(synthetic_root):
    ds = KittiDataset(synthetic_root)
    ids = ds.frame_ids("test")
    rng = np.random.default_rng(0)
    truths = [frame_truth(ds, f, RIG) for f in ids]
    dets = [pseudo_detections(ds, f, rng) for f in ids]
    geoms = [SensorGeometry.of(ds.calib(f), RIG) for f in ids]
    states = [fuse_frame(d.lidar, d.cameras, g, FusionConfig(), f, t.time_s) for d, g, f, t in zip(dets, geoms, ids, truths)]
    return ds, ids, truths, dets, geoms, states


@pytest.fixture(scope="module")
def background(tmp_path_factory):
    net = build_network(TrafficConfig(), tmp_path_factory.mktemp("net")).net
    return BevBackground.from_network(net, extent_m=60.0)


def png_size(path):
    with Image.open(path) as im:
        return im.size


def test_figure_5_writes_three_readable_pngs(frames, background, tmp_path):
    ds, ids, truths, dets, geoms, states = frames
    i = choose_figure5_frame(states)
    paths = save_figure_5(tmp_path, states[i], background, ds.image(ids[i], 2), dets[i].cameras[2], dets[i].lidar,
                          ds.points(ids[i]), geoms[i], 2, truths[i].boxes, 0.5, 0.5)
    for key, path in paths.items():
        w, h = png_size(path)
        assert w >= 600 and h >= 450, (key, w, h)
        assert path.stat().st_size > 10_000


def test_background_from_image_and_checks(background):
    img = np.zeros((100, 100, 3), dtype=np.uint8)
    assert BevBackground.from_image(img, 50.0).image.shape == (100, 100, 3)
    with pytest.raises(ValueError, match="background image"):
        BevBackground.from_image(np.zeros((100, 80, 3)), 50.0)
    assert len(background.polygons["road"]) == 16


def test_projected_lidar_centres_are_in_the_image(frames):
    _, _, _, dets, geoms, _ = frames
    uv = lidar_centres_in_image(dets[0].lidar, geoms[0], 2, 640, 480)
    assert uv.ndim == 2 and uv.shape[1] == 2
    assert np.all((uv >= 0) & (uv < [640, 480]))


def test_crop_window_stays_inside_the_image():
    for bbox in ([0.0, 0, 10, 10], [630.0, 470, 640, 480], [100.0, 100, 600, 470]):
        l, t, r, b = crop_window(np.array(bbox), 640, 480)
        assert 0 <= l < r <= 640 and 0 <= t < b <= 480
        assert (r - l) / (b - t) == pytest.approx(4 / 3)


def test_case_finder_on_constructed_detections(frames):
    ds, ids, truths, dets, geoms, _ = frames
    f = 0
    truth, geom = truths[f], geoms[f]
    seen = np.flatnonzero((truth.camera_rows >= 0).any(axis=0) & (truth.lidar_points > 0))
    assert len(seen) >= 2
    a, b = seen[0], seen[1]
    ka, kb = (int(np.flatnonzero(truth.camera_rows[:, i] >= 0)[0]) for i in (a, b))
    from roadside.geometry import transform_boxes

    lidar_boxes = transform_boxes(truth.boxes, np.linalg.inv(geom.lidar_to_world))
    # LiDAR finds everything but object a; camera kb sees everything but object b; other cameras see all
    keep = np.ones(len(truth), dtype=bool)
    keep[a] = False
    lidar = LidarDetections(lidar_boxes[keep], np.full(keep.sum(), 0.9), np.full(keep.sum(), "Car"))
    cams = []
    for k in range(4):
        rows = np.flatnonzero(truth.camera_rows[k] >= 0)
        if k == kb:
            rows = rows[rows != b]
        cams.append(CameraDetections(truth.camera_bbox[k, rows], np.full(len(rows), 0.9), np.full(len(rows), "vehicle")))
    cases = find_cases([truth], [FrameDetections(lidar, tuple(cams))], [geom], FusionConfig(), min_box_px=0.0)
    assert any(c.object == a and c.camera == ka for c in cases["lidar_miss"])
    assert all(c.object == a for c in cases["lidar_miss"])
    assert any(c.object == b and c.camera == kb for c in cases["camera_miss"])
    assert all((c.object, c.camera) == (b, kb) or truth.camera_rows[c.camera, c.object] < 0 for c in cases["camera_miss"])
    # perfect detectors: no case at all
    full = LidarDetections(lidar_boxes, np.full(len(truth), 0.9), np.full(len(truth), "Car"))
    allcams = tuple(CameraDetections(truth.camera_bbox[k, truth.camera_rows[k] >= 0], np.full(int((truth.camera_rows[k] >= 0).sum()), 0.9),
                                     np.full(int((truth.camera_rows[k] >= 0).sum()), "vehicle")) for k in range(4))
    none = find_cases([truth], [FrameDetections(full, allcams)], [geom], FusionConfig(), min_box_px=0.0)
    assert none["lidar_miss"] == [] and all(truth.camera_rows[c.camera, c.object] < 0 for c in none["camera_miss"])


def test_figure_6_writes_four_panels(frames, tmp_path):
    ds, ids, truths, dets, geoms, _ = frames
    cases = find_cases(truths, dets, geoms, FusionConfig())
    path = save_figure_6(tmp_path / "fig6.png", cases, lambda f, k: ds.image(ids[f], k), dets,
                         [ds.calib(i) for i in ids], geoms)
    w, h = png_size(path)
    assert w >= 900 and h >= 700
    empty = save_figure_6(tmp_path / "fig6_empty.png", {}, None, [], [], [])
    assert empty.is_file()


def test_choose_figure5_frame_prefers_the_paper_counts(frames):
    *_, states = frames
    i = choose_figure5_frame(states, target=(len(states[2]), states[2].count("matched"), states[2].count("camera"),
                                             states[2].count("lidar")))
    assert [len(states[i]), states[i].counts()] == [len(states[2]), states[2].counts()]
    with pytest.raises(ValueError):
        choose_figure5_frame([])


def test_longest_run_and_animation(frames, background, tmp_path):
    _, _, truths, _, _, states = frames
    a, b = longest_run([t.scenario for t in truths], [t.time_s for t in truths])
    assert (a, b) == (0, 4)
    with pytest.raises(ValueError, match="less than 10 s"):
        animate_twin(tmp_path / "short.gif", states[a:b], background)
    path = animate_twin(tmp_path / "twin.gif", states[a:b], background, min_seconds=4.0, size_px=320)
    with Image.open(path) as im:
        assert im.n_frames == 4 and im.size == (320, 320) and im.info["duration"] == 1000
