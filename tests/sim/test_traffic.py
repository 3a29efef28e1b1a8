import numpy as np
import pytest

from roadside.config import DatasetConfig, TrafficConfig
from roadside.sim.demand import make_scenario, write_scenario
from roadside.sim.network import build_network
from roadside.sim.traffic import TrafficSimulation, sumo_pose_to_box, vehicle_color


@pytest.mark.parametrize(
    "angle, expect_centre, expect_yaw",
    [(0.0, (10.0, -2.0), np.pi / 2), (90.0, (8.0, 0.0), 0.0), (180.0, (10.0, 2.0), -np.pi / 2),
     (270.0, (12.0, 0.0), -np.pi)],
)
def test_front_bumper_and_compass_to_centre_and_yaw(angle, expect_centre, expect_yaw):
    centre, yaw = sumo_pose_to_box(np.array([10.0, 0.0]), np.array(angle), np.array(4.0))
    np.testing.assert_allclose(centre, expect_centre, atol=1e-12)
    assert np.isclose(np.cos(yaw), np.cos(expect_yaw)) and np.isclose(np.sin(yaw), np.sin(expect_yaw))


def test_batched_conversion_shapes():
    centre, yaw = sumo_pose_to_box(np.zeros((3, 5, 2)), np.zeros((3, 5)), np.full((3, 5), 4.0))
    assert centre.shape == (3, 5, 2) and yaw.shape == (3, 5)


def test_colour_is_deterministic():
    assert np.array_equal(vehicle_color("f_N_left.3", 7), vehicle_color("f_N_left.3", 7))


def _run(tmp_path, seed):
    net = build_network(TrafficConfig(), tmp_path / "net").net
    s = make_scenario(DatasetConfig(), seed, 0)
    files = write_scenario(net, s, TrafficConfig(), end_s=200)
    with TrafficSimulation(files.sumocfg, s, 0.05) as sim:
        sim.advance(int(90 / 0.05))
        return sim.time_s, sim.vehicles()


def test_simulation_populates_and_repeats(tmp_path):
    t, states = _run(tmp_path, 3)
    assert t == pytest.approx(90.0)
    assert len(states) >= 5
    # boxes sit on the road, inside the network, with the vType's dimensions
    np.testing.assert_allclose(states.boxes[:, 2], states.boxes[:, 5] / 2)
    assert np.all(np.abs(states.boxes[:, :2]) <= 155)
    assert set(states.vclass) <= {"car", "van", "truck", "bus"}
    # vehicles drive on the right: on the east arm, westbound (yaw ~ pi) vehicles are north of the axis
    east = (states.boxes[:, 0] > 20) & (np.abs(np.cos(states.boxes[:, 6])) > 0.99)
    westbound = east & (np.cos(states.boxes[:, 6]) < 0)
    assert np.all(states.boxes[westbound, 1] > 0)
    t2, again = _run(tmp_path / "again", 3)
    np.testing.assert_array_equal(states.track_id, again.track_id)
    np.testing.assert_array_equal(states.boxes, again.boxes)
