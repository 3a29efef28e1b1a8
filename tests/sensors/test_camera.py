import numpy as np
import pytest
import trimesh

from roadside.geometry import box_corners, boxes_to_image_2d, transform_points
from roadside.kitti.calib import calib_from_rig
from roadside.rig import camera_intrinsics, camera_to_world, world_to_lidar
from roadside.scene import materials as mat
from roadside.scene.meshkit import Part, box_mesh, polygon_mesh
from roadside.scene.world import World
from roadside.sensors.camera import CameraRenderer
from roadside.sim.state import VehicleStates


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


def test_copied_sky_gives_the_pixels_of_drawing_the_dome_last(world, rig, renderer):
    """Each frame copies the sky rendered once at start; drawing the dome last behind the scene, every
    frame (the renderer's earlier way), gives the same colour, depth and instance bytes."""
    from roadside.scene.preview import queued_traffic

    renderer.set_vehicles(queued_traffic(world.layout, 25, np.random.default_rng(4)))
    fast = renderer._draw(list(range(rig.num_cameras)), renderer._flags, alpha=True)
    sky = (renderer._sky, 0, len(renderer._sky.primitives[0].indices))
    tiles = [(*renderer._tile(k), renderer._poses[k], [(renderer._vehicles.mesh, *renderer._vehicles.ranges[k]),
                                                       (renderer._static.mesh, *renderer._static.ranges[k]), sky])
             for k in range(rig.num_cameras)]
    drawn = renderer._renderer.render_tiles(renderer._scene, tiles, renderer.width, renderer.height, renderer._flags,
                                            (*renderer.lighting.sky_horizon, 0.0), alpha=True)
    assert np.array_equal(fast[0], drawn[0]) and np.array_equal(fast[2], drawn[2])
    assert np.array_equal(renderer._linear_depth(fast[1]), renderer._linear_depth(drawn[1]))
    assert (renderer._linear_depth(fast[1]) == 0).mean() > 0.02  # there is sky in the views


def _visible_fraction(states, instance, rig, k, i, n=256):
    """Share of vehicle i's front-facing visibility samples whose pixel in camera K shows vehicle i."""
    from roadside.scene.vehicles import visibility_samples_world

    pts, nrm = visibility_samples_world(states, n=n)
    T = camera_to_world(rig, k)
    eye = T[:3, 3]
    facing = np.sum(nrm[i] * (eye - pts[i]), axis=1) > 0
    cam = (pts[i][facing] - eye) @ T[:3, :3]  # world -> camera axes (x right, y down, z forward)
    uv = cam[:, :2] / cam[:, 2:] * rig.camera.f_px + [rig.camera.cx_px, rig.camera.cy_px]
    col, row = np.round(uv).astype(int).T
    inside = (cam[:, 2] > 0) & (col >= 0) & (col < rig.camera.width_px) & (row >= 0) & (row < rig.camera.height_px)
    return np.mean(instance[k][row[inside], col[inside]] == i)


def test_instance_masks_and_visibility_samples_measure_occlusion(renderer, rig):
    car = (15.0, -1.75, 4.5, 1.8, 1.5, "car")
    bus = (9.0, -1.75, 12.0, 2.55, 3.2, "bus")

    def frame(rows):
        return VehicleStates(np.array([f"v{i}" for i in range(len(rows))]), np.array([f"{r[5]}_0" for r in rows]),
                             np.array([r[5] for r in rows]),
                             np.array([[r[0], r[1], r[4] / 2, r[2], r[3], r[4], 0.0] for r in rows]),
                             np.full((len(rows), 3), 0.5), np.zeros(len(rows)))

    alone = frame([car])
    f = renderer.render_frame(alone)
    assert f.instance.shape == f.depth.shape and f.instance.dtype == np.int32
    assert set(np.unique(f.instance[2])) == {-1, 0} and set(np.unique(f.instance[[0, 1, 3]])) == {-1}
    assert np.all(f.depth[2][f.instance[2] == 0] > 10)  # the car's pixels are the car's depth
    assert _visible_fraction(alone, f.instance, rig, 2, 0) > 0.95
    hidden = frame([car, bus])  # the bus stands between camera 2 and the car
    f = renderer.render_frame(hidden)
    assert _visible_fraction(hidden, f.instance, rig, 2, 0) < 0.2
    assert _visible_fraction(hidden, f.instance, rig, 2, 1) > 0.95
    rgb, depth = renderer.render(hidden)
    np.testing.assert_array_equal(rgb, f.rgb)
    np.testing.assert_array_equal(depth, f.depth)


def test_instance_ids_index_the_frame_in_every_camera(world, renderer):
    from roadside.scene.preview import queued_traffic

    states = queued_traffic(world.layout, 30, np.random.default_rng(2))
    f = renderer.render_frame(states)
    seen = np.unique(f.instance)
    assert seen[0] == -1 and len(seen) > 10 and seen.max() < len(states)
    # every labelled pixel lies inside the projection of its vehicle's box in that camera
    calib = calib_from_rig(renderer.rig)
    for k in range(4):
        for i in np.unique(f.instance[k][f.instance[k] >= 0])[:8]:
            box = states.boxes[i].copy()
            box[:3] = transform_points(world_to_lidar(renderer.rig), box[None, :3])[0]
            ref = box_corners(box) @ calib.Tr_velo_to_cam[:, :3].T
            cam = ref @ calib.reference_to_camera(k)[:, :3].T
            bbox, _, _ = boxes_to_image_2d(cam[None], calib.intrinsics(k), 640, 480)
            rows, cols = np.nonzero(f.instance[k] == i)
            l, t, r, b = bbox[0]
            assert cols.min() >= l - 1 and cols.max() <= r + 1 and rows.min() >= t - 1 and rows.max() <= b + 1
