"""Fixtures shared by the scene and sensor tests: the intersection network, its world, the rig."""

import numpy as np
import pytest

from roadside.config import RigConfig, TrafficConfig
from roadside.scene.world import build_world
from roadside.sim.network import build_network


@pytest.fixture(scope="session")
def net_file(tmp_path_factory):
    return build_network(TrafficConfig(), tmp_path_factory.mktemp("net")).net


@pytest.fixture(scope="session")
def world(net_file):
    return build_world(net_file, TrafficConfig(), seed=0)


@pytest.fixture(scope="session")
def rig():
    return RigConfig()


def one_vehicle(x, y, yaw=0.0, vclass="car", dims=(4.5, 1.8, 1.5), vtype="car_0"):
    """VehicleStates holding a single vehicle whose box stands on the road at (x, y)."""
    from roadside.sim.state import VehicleStates

    l, w, h = dims
    return VehicleStates(np.array(["v0"]), np.array([vtype]), np.array([vclass]),
                         np.array([[x, y, h / 2, l, w, h, yaw]]), np.array([[0.8, 0.1, 0.1]]), np.zeros(1))


@pytest.fixture(scope="session")
def make_states():
    return one_vehicle


@pytest.fixture(scope="session")
def road_user_profile():
    """The smoke profile with a road-user set of one scenario, 12 s at 1 Hz, busy crossings (the counts need them)."""
    import dataclasses

    from roadside.config import load_profile
    from roadside.config.road_users import RoadUsersConfig, RoadUserSetConfig

    users = RoadUsersConfig(pedestrians_h_range=(900.0, 1000.0), bicycles_h_range=(250.0, 300.0),
                            set=RoadUserSetConfig(scenarios=1, duration_s=12.0, rate_hz=1.0, warmup_s=60.0))
    return dataclasses.replace(load_profile("smoke"), road_users=users)


@pytest.fixture(scope="session")
def road_user_set(road_user_profile, tmp_path_factory):
    """That profile's road-user set, recorded once per session (about 10 s)."""
    from roadside.dataset.road_users import ensure_road_user_set

    return ensure_road_user_set(road_user_profile, tmp_path_factory.mktemp("users") / "set", workers=1, progress=False)


@pytest.fixture
def hold_lock():
    """``hold(path)``: another process (a lane elsewhere) takes an exclusive ``flock`` on ``path`` and keeps it
    until it is killed (by the test, or at teardown); returns that process."""
    import subprocess
    import sys

    procs = []

    def hold(path):
        code = ("import fcntl, sys, time; f = open(sys.argv[1], 'a'); fcntl.flock(f, fcntl.LOCK_EX); "
                "print('held', flush=True); time.sleep(120)")
        proc = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, text=True)
        procs.append(proc)
        assert proc.stdout.readline().strip() == "held"
        return proc

    yield hold
    for proc in procs:
        proc.kill()
        proc.wait()
