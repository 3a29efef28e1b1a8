import numpy as np
import pytest

from roadside.geometry import box_corners, boxes_to_image_2d, transform_points
from roadside.kitti.calib import calib_from_rig
from roadside.rig import camera_intrinsics, camera_to_world, world_to_lidar
from roadside.scene import materials as mat
from roadside.scene.meshkit import Part, box_mesh, polygon_mesh
from roadside.scene.world import World
from roadside.sensors.camera import CameraRenderer
from roadside.sim.state import VehicleStates

import trimesh


@pytest.fixture(scope="module")
def renderer(world, rig):
    with CameraRenderer(world, rig) as r:
        yield r


BOX = np.array([20.0, 3.0, 1.0, 2.0, 2.0, 2.0, 0.0])  # world frame, in front of camera 2 (east)


@pytest.fixture(scope="module")
def box_renderer(world, rig):
    """A world of flat ground and one 2 m cube: exact silhouettes and depths to compare with."""
    ground = polygon_mesh(np.array([[-100, -100], [100, -100], [100, 100], [-100, 100]]), 0.0)
    cube = box_mesh(BOX[:3], BOX[3:6])
    parts = (Part("ground", trimesh.Trimesh(*ground, process=False), mat.GRASS),
             Part("cube", trimesh.Trimesh(*cube, process=False), mat.FACADE))
    with CameraRenderer(World(parts, world.layout, 100.0, 0), rig) as r:
        yield r


def _pixel_rays(rig, k, uv):
    """World-frame origin and directions (camera z = 1) of pixels ``uv`` (N, 2) of camera K."""
    T = camera_to_world(rig, k)
    d_cam = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(camera_intrinsics(rig.camera)).T
    return T[:3, 3], d_cam @ T[:3, :3].T


def test_cube_silhouette_is_where_the_calibration_projects_it(box_renderer, rig):
    calib = calib_from_rig(rig)
    corners = transform_points(world_to_lidar(rig), box_corners(BOX))
    uv, depth = calib.lidar_to_image(corners, 2)
    assert np.all(depth > 0)
    box_renderer.set_vehicles(VehicleStates.empty())
    _, d = box_renderer.render_view(2)
    ground = _ground_depth(rig, 2)
    mask = np.abs(d - ground) > 0.05
    rows, cols = np.nonzero(mask)
    # a pixel is covered when its centre (integer coordinates) is inside the projected outline
    assert cols.min() == pytest.approx(np.ceil(uv[:, 0].min()), abs=1)
    assert cols.max() == pytest.approx(np.floor(uv[:, 0].max()), abs=1)
    assert rows.min() == pytest.approx(np.ceil(uv[:, 1].min()), abs=1)
    assert rows.max() == pytest.approx(np.floor(uv[:, 1].max()), abs=1)


def _ground_depth(rig, k):
    """Expected depth (m along the optical axis) of the synthetic ground in every pixel of camera K; 0 where none."""
    H, W = rig.camera.height_px, rig.camera.width_px
    v, u = np.mgrid[0:H, 0:W]
    origin, d = _pixel_rays(rig, k, np.column_stack([u.ravel(), v.ravel()]).astype(float))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -origin[2] / d[:, 2]
    hit = origin + t[:, None] * d
    t[(d[:, 2] >= 0) | np.any(np.abs(hit[:, :2]) > 100, axis=1)] = 0.0  # beyond the ground's edge: sky
    return t.reshape(H, W)


def _ray_cast_depth(renderer_world, rig, k):
    """Depth of every pixel of camera K by ray casting the same triangles (open3d), 0 where none."""
    import open3d as o3d

    a = renderer_world.arrays()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(a.vertices), o3d.core.Tensor(a.faces.astype(np.uint32)))
    H, W = rig.camera.height_px, rig.camera.width_px
    v, u = np.mgrid[0:H, 0:W]
    origin, d = _pixel_rays(rig, k, np.column_stack([u.ravel(), v.ravel()]).astype(float))
    rays = np.concatenate([np.broadcast_to(origin, d.shape), d], 1).astype(np.float32)
    t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()  # in units of d, whose camera z is 1
    return np.where(np.isfinite(t), t, 0.0).reshape(H, W)


def test_depth_is_the_geometric_distance_along_the_optical_axis(box_renderer, rig):
    box_renderer.set_vehicles(VehicleStates.empty())
    _, d = box_renderer.render_view(2)
    expected = _ray_cast_depth(box_renderer.world, rig, 2)
    # away from silhouette edges (where a pixel centre may fall either side), depth is exact
    smooth = np.ones_like(expected, dtype=bool)
    for axis in (0, 1):
        for shift in (-1, 1):
            smooth &= np.abs(np.roll(expected, shift, axis) - expected) < 0.05 * np.maximum(expected, 1.0)
    near = smooth & (expected > 0) & (expected < 80)
    assert near.sum() > 100_000
    np.testing.assert_allclose(d[near], expected[near], rtol=2e-4, atol=2e-3)
    assert np.mean(np.abs(d - expected) < 0.01 * np.maximum(expected, 1)) > 0.995


def test_sky_has_depth_zero_and_looks_like_sky(box_renderer, rig):
    box_renderer.set_vehicles(VehicleStates.empty())
    rgb, d = box_renderer.render_view(2)
    assert np.all(d[:100] == 0.0)
    sky = rgb[:100].reshape(-1, 3).astype(int)
    assert np.all(sky[:, 2] > sky[:, 0])  # blue above red


def test_vehicle_in_front_of_camera_2_is_where_the_calibration_projects_it(renderer, rig, make_states):
    states = make_states(15.0, -1.75, yaw=0.0)
    calib = calib_from_rig(rig)
    box_l = transform_points(world_to_lidar(rig), states.boxes[:, :3])
    boxes_l = np.concatenate([box_l, states.boxes[:, 3:]], 1)
    corners_ref = calib.Tr_velo_to_cam[:, :3] @ box_corners(boxes_l)[0].T
    corners_cam = (calib.reference_to_camera(2)[:, :3] @ corners_ref).T
    bbox, _, _ = boxes_to_image_2d(corners_cam[None], calib.intrinsics(2), rig.camera.width_px, rig.camera.height_px)
    centre_uv, _ = calib.lidar_to_image(box_l[0], 2)

    renderer.set_vehicles(VehicleStates.empty())
    _, empty = renderer.render_view(2)
    rgb, d = renderer.render(states)
    mask = np.abs(d[2] - empty) > 0.15  # not the shadow, 5 mm above the road
    rows, cols = np.nonzero(mask)
    left, top, right, bottom = bbox[0]
    assert cols.min() >= left - 1 and cols.max() <= right + 1 and rows.min() >= top - 1 and rows.max() <= bottom + 1
    assert (cols.max() - cols.min()) > 0.85 * (right - left)  # the mesh fills its box
    assert abs(cols.mean() - centre_uv[0]) < 4 and abs(rows.mean() - centre_uv[1]) < 8
    # the vehicle shows in camera 2 only, painted in its body colour somewhere
    for k in (0, 1, 3):
        assert np.array_equal(d[k] == 0, renderer.render_view(k)[1] == 0)
    body = rgb[2][mask].astype(int)
    assert np.any((body[:, 0] > 2 * body[:, 1]) & (body[:, 0] > 60))


def test_render_shapes_and_types(renderer, rig):
    rgb, depth = renderer.render(VehicleStates.empty())
    K, H, W = rig.num_cameras, rig.camera.height_px, rig.camera.width_px
    assert rgb.shape == (K, H, W, 3) and rgb.dtype == np.uint8
    assert depth.shape == (K, H, W) and depth.dtype == np.float32
    assert np.all(depth >= 0) and depth.max() < 400
    assert (depth == 0).mean() > 0.02 and (depth > 0).mean() > 0.5  # sky above, a street below


def test_pruning_hidden_static_triangles_changes_no_pixel(world, rig, renderer):
    from roadside.scene.preview import queued_traffic

    states = queued_traffic(world.layout, 25, np.random.default_rng(9))
    with CameraRenderer(world, rig, prune_hidden=False) as full:
        rgb_full, depth_full = full.render(states)
        all_faces = full.static_triangles
    rgb, depth = renderer.render(states)
    assert sum(renderer.static_triangles) < 0.7 * sum(all_faces)
    assert np.mean(rgb != rgb_full) < 1e-4  # a handful of pixels on exact depth ties at most
    assert np.mean(np.abs(depth - depth_full) > 1e-3) < 1e-4
