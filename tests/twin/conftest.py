import numpy as np
import pytest

from roadside.config import RigConfig, TrafficConfig
from roadside.config.fusion import FusionConfig
from roadside.fusion.fuse import fuse_frame
from roadside.fusion.sensors import SensorGeometry
from roadside.kitti.dataset import KittiDataset
from roadside.sim.network import build_network
from roadside.twin.synthetic import pseudo_detections, write_synthetic_dataset
from roadside.twin.truth import frame_truth
from roadside.twin.views import BevBackground

RIG = RigConfig()


@pytest.fixture(scope="session")
def synthetic_root(tmp_path_factory):
    """A small synthetic dataset (3 scenarios x 4 frames, the last scenario the test split)."""
    return write_synthetic_dataset(tmp_path_factory.mktemp("synthetic"), frames_per_scenario=4, scenarios=3, seed=1,
                                   vehicles=14)


@pytest.fixture(scope="session")
def frames(synthetic_root):
    """The synthetic test split: ids, truths, pseudo-detections, geometries and fused states."""
    ds = KittiDataset(synthetic_root)
    ids = ds.frame_ids("test")
    rng = np.random.default_rng(0)
    truths = [frame_truth(ds, f, RIG) for f in ids]
    dets = [pseudo_detections(ds, f, rng) for f in ids]
    geoms = [SensorGeometry.of(ds.calib(f), RIG) for f in ids]
    states = [fuse_frame(d.lidar, d.cameras, g, FusionConfig(), f, t.time_s) for d, g, f, t in zip(dets, geoms, ids, truths)]
    return ds, ids, truths, dets, geoms, states


@pytest.fixture(scope="session")
def background(tmp_path_factory):
    """The default network's surfaces as the BEV background."""
    net = build_network(TrafficConfig(), tmp_path_factory.mktemp("net")).net
    return BevBackground.from_network(net, extent_m=60.0)
