import numpy as np
import open3d as o3d
import pytest

from roadside.config import TrafficConfig
from roadside.scene.layout import read_layout
from roadside.scene.roads import KERB_HEIGHT_M, lane_polygon, sumo_road_polygons
from roadside.scene.world import build_world

ROAD_PARTS = ("road", "lane_marking", "centre_line", "stop_line", "crosswalk")


class Probe:
    """Vertical rays against the world: height and part name of the first surface hit."""

    def __init__(self, world):
        a = world.arrays()
        self.world, self.face_part = world, a.face_part
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(a.vertices), o3d.core.Tensor(a.faces.astype(np.uint32)))

    def cast(self, xy, z0, dz):
        rays = np.zeros((len(xy), 6), dtype=np.float32)
        rays[:, :2], rays[:, 2], rays[:, 5] = xy, z0, dz
        out = self.scene.cast_rays(o3d.core.Tensor(rays))
        t = out["t_hit"].numpy()
        assert np.all(np.isfinite(t)), "a probe ray hit nothing"
        names = [self.world.parts[self.face_part[p]].name for p in out["primitive_ids"].numpy()]
        return z0 + dz * t, names

    def from_above(self, xy, z0=0.6):  # below signal masts, canopies and lamp arms
        return self.cast(np.asarray(xy), z0, -1.0)


@pytest.fixture(scope="module")
def probe(world):
    return Probe(world)


def _inside(poly, n, rng, margin):
    """n random points inside a rectangle lane polygon, ``margin`` metres from its sides."""
    a, b, d = poly[0], poly[1], poly[3]
    u, v = b - a, d - a
    su = rng.uniform(margin / np.linalg.norm(u), 1 - margin / np.linalg.norm(u), n)
    sv = rng.uniform(margin / np.linalg.norm(v), 1 - margin / np.linalg.norm(v), n)
    return a + su[:, None] * u + sv[:, None] * v


def test_road_surface_exactly_where_sumo_has_vehicle_lanes(world, probe):
    rng = np.random.default_rng(0)
    layout = world.layout
    for lane in layout.vehicle_lanes:
        xy = _inside(lane_polygon(lane.shape, lane.width), 40, rng, margin=0.05)
        z, names = probe.from_above(xy)
        np.testing.assert_allclose(z, 0.0, atol=0.011, err_msg=lane.id)
        assert set(names) <= set(ROAD_PARTS), (lane.id, set(names))


def test_kerb_and_sidewalks_where_sumo_has_pedestrian_lanes(world, probe):
    rng = np.random.default_rng(1)
    for lane in world.layout.sidewalks:
        xy = _inside(lane_polygon(lane.shape, lane.width), 40, rng, margin=0.05)
        z, names = probe.from_above(xy)
        np.testing.assert_allclose(z, KERB_HEIGHT_M, atol=1e-5, err_msg=lane.id)
        assert set(names) == {"sidewalk"}
    for ring in world.layout.walking_areas:
        z, names = probe.from_above(ring.mean(0, keepdims=True))
        assert z[0] == pytest.approx(KERB_HEIGHT_M, abs=1e-5) and names == ["sidewalk"]


def test_kerb_edge_lies_on_the_sumo_lane_border(world, probe):
    # 10 cm either side of the outer edge of every rightmost vehicle lane: road, then kerb top
    for edge_id in world.layout.edge_ids:
        lane = world.layout.edge_lanes(edge_id)[0]
        t = lane.direction
        right = np.array([t[1], -t[0]])
        mid = lane.shape.mean(0) + right * lane.width / 2
        z, _ = probe.from_above([mid - 0.1 * right, mid + 0.1 * right])
        assert z[0] == pytest.approx(0.0, abs=0.011) and z[1] == pytest.approx(KERB_HEIGHT_M, abs=1e-5), edge_id


def test_crosswalk_stripes_lie_on_the_crossings(world):
    crossings = [lane_polygon(c.shape, c.width) for c in world.layout.crossings]
    assert len(crossings) == 4
    for part in world.select("crosswalk"):
        centres = part.mesh.triangles_center[:, :2]
        lo = np.array([p.min(0) for p in crossings])
        hi = np.array([p.max(0) for p in crossings])
        inside = np.all((centres[:, None] >= lo - 1e-6) & (centres[:, None] <= hi + 1e-6), -1).any(1)
        assert inside.all()


def test_junction_and_markings_come_from_the_net(world):
    layout = world.layout
    assert layout.junction_id == "C"
    assert len(layout.incoming_edges) == 4 and len(layout.vehicle_lanes) == 16
    assert len(world.select("stop_line")) == 1 and len(world.select("stop_line")[0].mesh.faces) == 2 * 4
    # every SUMO drivable polygon lies inside the world, which reaches past the arms
    extent = max(np.abs(p).max() for p in sumo_road_polygons(layout))
    assert world.extent_m > extent + 10


def test_flat_surfaces_face_up_and_lidar_reflectivity_ordering(world):
    for part in world.select(*ROAD_PARTS, "sidewalk", "lawn", "roof"):
        assert np.all(part.mesh.face_normals[:, 2] > 0.999), part.name
    refl = {p.name: p.material.reflectivity for p in world.parts}
    assert refl["road"] < refl["lane_marking"] and refl["road"] < refl["crosswalk"]
    assert min(p.material.reflectivity for p in world.select("signs")) > 0.8 > refl["lane_marking"]
    a = world.arrays()
    assert a.face_reflectivity.min() >= 0 and a.face_reflectivity.max() <= 1
    assert len(a.faces) == world.num_triangles == len(a.face_part)


def test_city_has_buildings_windows_trees_and_furniture(world):
    names = {p.name.rstrip("0123456789_") for p in world.parts}
    assert {"building", "windows", "roof", "tree_trunks", "tree_canopies", "signal_heads", "signal_lenses",
            "signal_poles", "street_lights", "signs", "lawn", "kerb"} <= names
    heights = [p.mesh.bounds[1, 2] for p in world.select("building_")]
    assert len(heights) >= 20 and np.ptp(heights) > 10  # varied skyline


def test_nothing_stands_at_the_pole(world):
    v = world.arrays().vertices
    near = np.linalg.norm(v[:, :2], axis=1) < 4.0
    assert not np.any(near & (v[:, 2] > 0.05))


def test_seed_is_the_only_source_of_variation(net_file, world):
    again = build_world(net_file, TrafficConfig(), seed=0)
    np.testing.assert_array_equal(again.arrays().vertices, world.arrays().vertices)
    other = build_world(net_file, TrafficConfig(), seed=1)
    assert other.arrays().vertices.shape != world.arrays().vertices.shape or \
        not np.array_equal(other.arrays().vertices, world.arrays().vertices)


def test_missing_net_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such SUMO network"):
        read_layout(tmp_path / "missing.net.xml")
