import numpy as np
import pytest

from roadside.config import LidarConfig
from roadside.geometry import transform_points
from roadside.rig import world_to_lidar
from roadside.sensors.lidar import Lidar, RayHits, ray_directions, ray_elevations_deg
from roadside.sim.state import VehicleStates


@pytest.fixture(scope="module")
def lidar(world, rig):
    return Lidar(world, rig)


def test_ray_pattern_is_table_2():
    cfg = LidarConfig()
    d = ray_directions(cfg)
    assert cfg.azimuth_steps == 390 and len(d) == 64 * 390
    el = np.degrees(np.arcsin(d[:, 2])).reshape(64, 390)
    np.testing.assert_allclose(el[:, 0], np.linspace(5.0, -35.0, 64), atol=1e-4)
    assert np.ptp(el, axis=1).max() < 1e-4  # one elevation per channel
    az = np.degrees(np.arctan2(d[:, 1], d[:, 0])).reshape(64, 390) % 360
    np.testing.assert_allclose(np.diff(az[0]), 360 / 390, atol=1e-3)
    np.testing.assert_allclose(ray_elevations_deg(cfg)[[0, -1]], [5.0, -35.0])


def test_ground_below_the_pole_is_at_minus_pole_height(lidar, rig):
    points, instance = lidar.scan(VehicleStates.empty(), np.random.default_rng(0))
    assert points.dtype == np.float32 and points.shape[1] == 4 and instance.dtype == np.int32
    assert np.all(instance == -1)
    r = np.linalg.norm(points[:, :2], axis=1)
    # the lowest beam (-35 deg) meets the junction's asphalt 3.17 / tan(35 deg) = 4.53 m out
    lowest = np.abs(np.degrees(np.arctan2(points[:, 2], r)) + 35) < 0.3
    assert lowest.sum() > 250  # 390 rays, 20 % dropped
    np.testing.assert_allclose(np.median(points[lowest, 2]), -rig.height_m, atol=0.005)
    np.testing.assert_allclose(np.median(r[lowest]), rig.height_m / np.tan(np.radians(35)), atol=0.02)


def test_vehicle_20_m_away_is_hit_and_labelled(lidar, rig, make_states):
    states = make_states(20.0, -1.75)
    points, instance = lidar.scan(states, np.random.default_rng(0))
    on = instance == 0
    assert on.sum() > 20  # 25,000 rays per sweep: ~0.9 deg x 0.63 deg per ray
    box = states.boxes[0]
    local = transform_points(world_to_lidar(rig), box[None, :3])[0]
    lo = local - box[3:6] / 2 - 0.05
    hi = local + box[3:6] / 2 + 0.05
    assert np.all((points[on, :3] >= lo) & (points[on, :3] <= hi))
    # nothing labelled as the world lies inside the vehicle's box
    off = points[~on, :3]
    assert not np.any(np.all((off >= lo + 0.1) & (off <= hi - 0.1), axis=1))
    # the car (1.5 m high, 20 m out) shadows the road from 22.5 m to 3.17 / tan(4.77 deg) = 38 m behind it
    empty, _ = lidar.scan(VehicleStates.empty(), np.random.default_rng(0))

    def shadowed(p):
        az = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
        r = np.linalg.norm(p[:, :2], axis=1)
        half = np.degrees(np.arctan2(0.8, 22.0))
        centre = np.degrees(np.arctan2(-1.75, 20.0))
        return (np.abs(az - centre) < half) & (r > 23.5) & (r < 36.0) & (p[:, 2] < -3.0)

    assert shadowed(empty[:, :3]).sum() >= 5
    assert shadowed(off).sum() == 0


def _synthetic_hits(n=40_000):
    rng = np.random.default_rng(7)
    return RayHits(ray_index=np.arange(n, dtype=np.int32) % 24960,
                   range_m=rng.uniform(5, 90, n).astype(np.float32),
                   reflectivity=np.where(np.arange(n) % 4 == 0, 1.0, 0.3).astype(np.float32),
                   instance=np.full(n, -1, dtype=np.int32))


def test_dropoff_spares_bright_returns_and_drops_20_percent_of_the_rest(lidar):
    hits = _synthetic_hits()
    cfg = lidar.config
    points, _, kept = lidar.measure(hits, np.random.default_rng(1))
    intensity = hits.reflectivity * np.exp(-cfg.attenuation_per_m * hits.range_m)
    bright = intensity > cfg.dropoff_intensity_limit
    assert bright.sum() > 1000
    kept_mask = np.zeros(len(hits), dtype=bool)
    kept_mask[kept] = True
    assert kept_mask[bright].all()
    assert 1 - kept_mask[~bright].mean() == pytest.approx(cfg.dropoff_rate, abs=0.01)


def test_intensity_model_and_range_noise(lidar):
    hits = _synthetic_hits()
    cfg = lidar.config
    points, _, kept = lidar.measure(hits, np.random.default_rng(2))
    expected = hits.reflectivity[kept] * np.exp(-cfg.attenuation_per_m * hits.range_m[kept])
    np.testing.assert_allclose(points[:, 3], expected, rtol=1e-5)
    err = np.linalg.norm(points[:, :3], axis=1) - hits.range_m[kept]
    assert abs(err.mean()) < 0.0005
    assert err.std() == pytest.approx(cfg.noise_stddev_m, rel=0.05)
    # the noise is along the ray: every point keeps its ray's direction
    dirs = points[:, :3] / np.linalg.norm(points[:, :3], axis=1, keepdims=True)
    np.testing.assert_allclose(dirs, lidar.directions[hits.ray_index[kept]], atol=1e-5)


def test_real_sweep_statistics(lidar, make_states):
    states = make_states(12.0, -1.75)
    hits = lidar.cast(states)
    points, instance, kept = lidar.measure(hits, np.random.default_rng(3))
    assert 0.5 * lidar.num_rays < len(hits) < lidar.num_rays
    assert len(points) == pytest.approx(0.8 * len(hits), rel=0.05)
    assert np.linalg.norm(points[:, :3], axis=1).max() <= lidar.config.range_m + 0.1
    assert points[:, 3].min() >= 0 and points[:, 3].max() <= 1
    assert np.array_equal(instance, hits.instance[kept])


def test_same_rng_same_sweep(lidar, make_states):
    states = make_states(15.0, 1.75, yaw=np.pi)
    a = lidar.scan(states, np.random.default_rng(11))
    b = lidar.scan(states, np.random.default_rng(11))
    c = lidar.scan(states, np.random.default_rng(12))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0][:, :3], c[0][:, :3]) if len(a[0]) == len(c[0]) else True


def test_per_model_casting_equals_casting_the_posed_frame(lidar, world):
    # the fast path (cached model scenes, only candidate rays) must change nothing
    from roadside.scene.preview import queued_traffic
    from roadside.scene.vehicles import pose_vehicles

    states = queued_traffic(world.layout, 30, np.random.default_rng(4))
    fast, slow = lidar.cast(states), lidar.cast(pose_vehicles(states))
    assert (fast.instance >= 0).sum() > 500
    np.testing.assert_array_equal(fast.ray_index, slow.ray_index)
    np.testing.assert_array_equal(fast.instance, slow.instance)
    np.testing.assert_allclose(fast.range_m, slow.range_m, atol=1e-4)
    np.testing.assert_array_equal(fast.reflectivity, slow.reflectivity)
    # candidate rays are few: most of the sweep never needs the vehicles
    assert sum(len(r) for r in lidar.candidate_rays(states.boxes)) < 0.25 * lidar.num_rays
