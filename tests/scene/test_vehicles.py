import numpy as np
import open3d as o3d
import pytest

from roadside.geometry import box_corners
from roadside.scene.vehicles import (
    BODY,
    GLASS,
    TYRE,
    VEHICLE_MATERIALS,
    pose_vehicles,
    vehicle_model,
    vehicle_to_world,
    visibility_samples,
)
from roadside.sim.state import VehicleStates

CASES = [("car", "car_0", (4.5, 1.8, 1.5)), ("car", "car_1", (3.9, 1.7, 1.42)), ("car", "car_2", (4.9, 1.9, 1.7)),
         ("van", "van_0", (5.3, 2.05, 2.3)), ("truck", "truck_0", (9.5, 2.5, 3.6)), ("truck", "truck_1", (7.0, 2.4, 3.0)),
         ("bus", "bus_0", (12.0, 2.55, 3.2)), ("bus", "bus_1", (14.0, 2.55, 3.3))]


@pytest.mark.parametrize("vclass,vtype,dims", CASES)
def test_mesh_extents_are_the_box_and_it_stands_on_the_road(vclass, vtype, dims):
    m = vehicle_model(vclass, vtype, dims)
    l, w, h = dims
    np.testing.assert_allclose(m.vertices.min(0), [-l / 2, -w / 2, 0.0], atol=1e-5)
    np.testing.assert_allclose(m.vertices.max(0), [l / 2, w / 2, h], atol=1e-5)
    assert {BODY, GLASS, TYRE} <= set(np.unique(m.face_material).tolist())
    wheel_bottom = m.vertices[m.vertex_material == TYRE][:, 2].min()
    assert wheel_bottom == pytest.approx(0.0, abs=1e-5)


@pytest.mark.parametrize("vclass,vtype,dims", CASES)
def test_visible_faces_are_wound_outwards(vclass, vtype, dims):
    # rays from all around and above: every first hit is a front face (needed for back-face culling)
    m = vehicle_model(vclass, vtype, dims)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(m.vertices), o3d.core.Tensor(m.faces.astype(np.uint32)))
    az = np.radians(np.arange(0, 360, 7.5))
    el = np.radians([5.0, 20.0, 45.0, 80.0])
    A, E = np.meshgrid(az, el)
    d = -np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], -1).reshape(-1, 3)
    rng = np.random.default_rng(0)
    target = rng.uniform(-0.4, 0.4, (len(d), 3)) * np.array(dims) + [0, 0, dims[2] / 2]
    origin = target - 30 * d
    out = scene.cast_rays(o3d.core.Tensor(np.concatenate([origin, d], 1).astype(np.float32)))
    hit = np.isfinite(out["t_hit"].numpy())
    normals = out["primitive_normals"].numpy()[hit]
    assert hit.mean() > 0.5
    assert np.all(np.sum(normals * d[hit], 1) < 1e-6)


def test_body_is_painted_and_other_parts_keep_their_material():
    m = vehicle_model("car", "car_0", (4.5, 1.8, 1.5))
    colours = m.vertex_colors(np.array([0.1, 0.2, 0.9]))
    body, glass = colours[m.vertex_material == BODY], colours[m.vertex_material == GLASS]
    np.testing.assert_allclose(body, np.broadcast_to([0.1, 0.2, 0.9], body.shape), atol=1e-6)
    np.testing.assert_allclose(glass, np.broadcast_to(VEHICLE_MATERIALS[GLASS].color, glass.shape), atol=1e-6)
    assert vehicle_model("car", "car_0", (4.5, 1.8, 1.5)) is m  # cached per (class, style, dims)


def test_unknown_class_and_bad_dims_are_errors():
    with pytest.raises(ValueError, match="unknown vehicle class"):
        vehicle_model("tram", "t", (20.0, 2.5, 3.5))
    with pytest.raises(ValueError, match="out of range"):
        vehicle_model("car", "c", (0.2, 1.8, 1.5))


def test_vehicle_to_world_maps_the_mesh_onto_its_box():
    box = np.array([12.0, -3.0, 0.8, 4.2, 1.8, 1.6, 0.7])
    m = vehicle_model("car", "car_0", box[3:6])
    T = vehicle_to_world(box[None])[0]
    world = m.vertices @ T[:3, :3].T + T[:3, 3]
    lo_hi = np.array([[-2.1, -0.9, 0.0], [2.1, 0.9, 1.6]])
    corners = np.array([[x, y, z] for x in lo_hi[:, 0] for y in lo_hi[:, 1] for z in lo_hi[:, 2]])
    expected = np.sort((corners @ T[:3, :3].T + T[:3, 3]), 0)
    np.testing.assert_allclose(np.sort(box_corners(box), 0), expected, atol=1e-9)
    assert world[:, 2].min() == pytest.approx(0.0, abs=1e-5)


@pytest.mark.parametrize("vclass,vtype,dims", CASES[::3])
def test_visibility_samples_lie_on_the_outer_surface(vclass, vtype, dims):
    pts, nrm = visibility_samples(vclass, vtype, dims, n=200, seed=3)
    assert pts.shape == (200, 3) and nrm.shape == (200, 3) and pts.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-5)
    assert np.all(nrm[:, 2] > -0.5)
    m = vehicle_model(vclass, vtype, dims)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(m.vertices), o3d.core.Tensor(m.faces.astype(np.uint32)))
    dist = scene.compute_distance(o3d.core.Tensor(pts)).numpy()
    assert dist.max() < 1e-3  # on the surface (float32)
    # nothing of the vehicle itself lies in front of a sample along its normal
    rays = np.concatenate([pts + 2e-3 * nrm, nrm], 1).astype(np.float32)
    assert not np.isfinite(scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()).any()
    again = visibility_samples(vclass, vtype, dims, n=200, seed=3)
    assert again[0] is pts  # cached
    assert not np.array_equal(visibility_samples(vclass, vtype, dims, n=200, seed=4)[0], pts)
    with pytest.raises(ValueError):
        pts[0, 0] = 1.0  # read-only: a cache must not be edited by a caller


def test_samples_cover_every_side():
    pts, nrm = visibility_samples("car", "car_0", (4.5, 1.8, 1.5), n=400)
    for axis, sign in [(0, 1), (0, -1), (1, 1), (1, -1), (2, 1)]:
        assert np.sum(sign * nrm[:, axis] > 0.7) >= 10, (axis, sign)


def test_pose_vehicles_batches_the_frame():
    boxes = np.array([[5.0, 1.0, 0.75, 4.5, 1.8, 1.5, 0.3], [-20.0, 3.0, 1.6, 12.0, 2.55, 3.2, 2.0]])
    states = VehicleStates(np.array(["a", "b"]), np.array(["car_0", "bus_0"]), np.array(["car", "bus"]), boxes,
                           np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), np.zeros(2))
    posed = pose_vehicles(states)
    for i in range(2):
        faces = posed.faces[posed.face_instance == i]
        v = posed.vertices[np.unique(faces)]
        T = np.linalg.inv(vehicle_to_world(boxes[i:i + 1])[0])
        local = v @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(local.max(0), [boxes[i, 3] / 2, boxes[i, 4] / 2, boxes[i, 5]], atol=1e-4)
    assert len(posed.face_reflectivity) == len(posed.faces)
    assert len(pose_vehicles(VehicleStates.empty())) == 0


def test_visibility_samples_world_sit_on_the_boxes():
    from roadside.scene.vehicles import visibility_samples_world

    boxes = np.array([[5.0, 1.0, 0.75, 4.5, 1.8, 1.5, 0.3], [-20.0, 3.0, 1.6, 12.0, 2.55, 3.2, 2.0]])
    states = VehicleStates(np.array(["a", "b"]), np.array(["car_0", "bus_0"]), np.array(["car", "bus"]), boxes,
                           np.zeros((2, 3)), np.zeros(2))
    pts, nrm = visibility_samples_world(states, n=64)
    assert pts.shape == (2, 64, 3) and nrm.shape == (2, 64, 3)
    for i in range(2):
        T = np.linalg.inv(vehicle_to_world(boxes[i:i + 1])[0])
        local = pts[i] @ T[:3, :3].T + T[:3, 3]
        l, w, h = boxes[i, 3:6]
        assert np.all(np.abs(local[:, 0]) <= l / 2 + 1e-4) and np.all(np.abs(local[:, 1]) <= w / 2 + 1e-4)
        assert np.all((local[:, 2] >= -1e-4) & (local[:, 2] <= h + 1e-4))
        np.testing.assert_allclose(np.linalg.norm(nrm[i], axis=1), 1.0, atol=1e-5)
