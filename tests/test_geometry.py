import numpy as np
import pytest

from roadside.config import RigConfig
from roadside.geometry import (
    box_corners,
    boxes_to_image_2d,
    camera_to_image,
    kitti_to_lidar_boxes,
    lidar_boxes_to_kitti,
    lidar_to_reference,
    reference_to_lidar,
    rotation_y_to_yaw,
    wrap_angle,
    yaw_to_rotation_y,
)
from roadside.kitti.calib import calib_from_rig
from roadside.rig import camera_intrinsics, camera_to_world, lidar_to_world, reference_to_camera

TR = calib_from_rig(RigConfig()).Tr_velo_to_cam


def test_level_reference_axes():
    # lidar +x (forward) -> reference +z; lidar +y (left) -> reference -x; lidar +z (up) -> reference -y
    pts = np.eye(3)
    ref = lidar_to_reference(pts, TR)
    np.testing.assert_allclose(ref, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)
    np.testing.assert_allclose(reference_to_lidar(ref, TR), pts, atol=1e-12)


def test_rotation_y_is_minus_yaw_minus_half_pi():
    yaw = np.linspace(-3, 3, 13)
    np.testing.assert_allclose(yaw_to_rotation_y(yaw, TR), wrap_angle(-yaw - np.pi / 2), atol=1e-12)
    np.testing.assert_allclose(wrap_angle(rotation_y_to_yaw(yaw_to_rotation_y(yaw, TR), TR) - yaw), 0, atol=1e-12)


def test_kitti_box_roundtrip_batched():
    rng = np.random.default_rng(0)
    boxes = np.concatenate([rng.uniform(-50, 50, (5, 4, 3)), rng.uniform(1, 10, (5, 4, 3)),
                            rng.uniform(-np.pi, np.pi, (5, 4, 1))], -1)
    loc, dims, ry = lidar_boxes_to_kitti(boxes, TR)
    assert loc.shape == (5, 4, 3) and dims.shape == (5, 4, 3) and ry.shape == (5, 4)
    back = kitti_to_lidar_boxes(loc, dims, ry, TR)
    np.testing.assert_allclose(back[..., :6], boxes[..., :6], atol=1e-9)
    np.testing.assert_allclose(wrap_angle(back[..., 6] - boxes[..., 6]), 0, atol=1e-9)
    # KITTI location is the bottom centre: reference y (down) of it is larger than the centre's by h/2
    centre_ref = lidar_to_reference(boxes[..., :3], TR)
    np.testing.assert_allclose(loc[..., 1] - centre_ref[..., 1], boxes[..., 5] / 2, atol=1e-9)


def test_box_corners_extent_and_heading():
    box = np.array([1.0, 2.0, 0.5, 4.0, 2.0, 1.0, 0.0])
    c = box_corners(box)
    np.testing.assert_allclose(c.min(0), [-1, 1, 0])
    np.testing.assert_allclose(c.max(0), [3, 3, 1])
    turned = box_corners(np.array([0, 0, 0, 4.0, 2.0, 1.0, np.pi / 2]))
    np.testing.assert_allclose(np.ptp(turned[:, 0]), 2.0, atol=1e-12)
    np.testing.assert_allclose(np.ptp(turned[:, 1]), 4.0, atol=1e-12)


def test_camera_to_image_principal_point():
    K = camera_intrinsics(RigConfig().camera)
    uv, depth = camera_to_image(np.array([[0.0, 0.0, 5.0], [5.0, 0.0, 5.0]]), K)
    np.testing.assert_allclose(uv, [[320, 240], [640, 240]])  # 45 degrees right = image edge (90 deg FOV)
    np.testing.assert_allclose(depth, [5, 5])


@pytest.mark.parametrize("k", range(4))
def test_each_camera_sees_its_arm(k):
    rig = RigConfig()
    calib = calib_from_rig(rig)
    yaw = np.radians(rig.camera_yaws_deg[k])
    ground = np.array([30 * np.cos(yaw), 30 * np.sin(yaw), -rig.height_m])  # on the road, 30 m along the arm
    uv, depth = calib.lidar_to_image(ground, k)
    assert depth > 0
    assert uv[0] == pytest.approx(320, abs=1e-6)
    # the ray dips atan(h / 30 m) below the horizon, the optical axis rig.camera.pitch_deg
    dip = np.arctan2(rig.height_m, 30.0) - np.radians(rig.camera.pitch_deg)
    assert uv[1] == pytest.approx(240 + 320 * np.tan(dip), abs=1e-6)
    for other in range(4):
        if other != k and abs(rig.camera_yaws_deg[other] - rig.camera_yaws_deg[k]) % 360 == 180:
            assert calib.lidar_to_image(ground, other)[1] < 0  # behind the opposite camera


def test_camera_pose_consistent_with_projection():
    rig = RigConfig()
    k = 1
    pose = camera_to_world(rig, k)
    world_pt = np.array([3.0, -25.0, 0.0])
    cam_pt = np.linalg.inv(pose) @ np.append(world_pt, 1)
    lidar_pt = (np.linalg.inv(lidar_to_world(rig)) @ np.append(world_pt, 1))[:3]
    via_ref = reference_to_camera(rig, k) @ np.append(lidar_to_reference(lidar_pt, TR), 1)
    np.testing.assert_allclose(cam_pt[:3], via_ref, atol=1e-9)


def test_2d_box_of_box_in_front_and_truncated():
    K = camera_intrinsics(RigConfig().camera)
    # camera frame: x right, y down, z forward. A box 20 m ahead, centred.
    def corners(x, y, z, l, w, h):
        signs = np.array([[i, j, k] for i in (-.5, .5) for j in (-.5, .5) for k in (-.5, .5)])
        return (np.array([x, y, z]) + signs * [l, h, w])[None]
    bbox, trunc, front = boxes_to_image_2d(corners(0, 0, 20, 2, 2, 2), K, 640, 480)
    assert front[0] and trunc[0] == pytest.approx(0)
    assert bbox[0, 0] < 320 < bbox[0, 2] and bbox[0, 1] < 240 < bbox[0, 3]
    bbox, trunc, front = boxes_to_image_2d(corners(20, 0, 20, 4, 2, 2), K, 640, 480)  # straddles the right edge
    assert front[0] and 0.2 < trunc[0] < 0.8 and bbox[0, 2] == 640
    bbox, trunc, front = boxes_to_image_2d(corners(0, 0, -20, 2, 2, 2), K, 640, 480)  # behind
    assert not front[0] and trunc[0] == 1.0


def test_2d_box_of_box_crossing_near_plane_reaches_edge():
    K = camera_intrinsics(RigConfig().camera)
    signs = np.array([[i, j, k] for i in (-.5, .5) for j in (-.5, .5) for k in (-.5, .5)])
    corners = (np.array([0.0, 1.0, 1.0]) + signs * [2, 1, 6])[None]  # from z=-2 to z=4: partly behind
    bbox, trunc, front = boxes_to_image_2d(corners, K, 640, 480)
    assert front[0]
    assert bbox[0, 0] == 0 and bbox[0, 2] == 640  # near-plane cut spans the whole width
    assert trunc[0] > 0.5


@pytest.mark.parametrize("rig", [RigConfig(), RigConfig(height_m=5.0, lidar_yaw_deg=30.0, camera_yaws_deg=(10.0, 100.0, 190.0, 280.0))])
def test_image_to_ground_inverts_the_projection_of_road_points_for_every_camera(rig):
    from roadside.geometry import image_to_ground

    calib = calib_from_rig(rig)
    rng = np.random.default_rng(3)
    for k in range(rig.num_cameras):
        yaw = np.radians(rig.camera_yaws_deg[k])
        dist = rng.uniform(4.0, 90.0, 200)
        lateral = rng.uniform(-0.9, 0.9, 200) * dist  # inside the 90 degree FOV
        road = np.stack([dist * np.cos(yaw) - lateral * np.sin(yaw), dist * np.sin(yaw) + lateral * np.cos(yaw),
                         np.full(200, -rig.height_m)], -1)  # lidar frame, on the road
        uv, depth = calib.lidar_to_image(road, k)  # Eq. (1)
        assert np.all(depth > 0)
        back, valid = image_to_ground(uv, calib.intrinsics(k), calib.camera_to_lidar(k), -rig.height_m)
        assert valid.all()
        np.testing.assert_allclose(back, road, atol=1e-8)


def test_image_to_ground_rejects_pixels_at_or_above_the_horizon():
    from roadside.geometry import image_to_ground

    rig = RigConfig()
    calib = calib_from_rig(rig)
    horizon_v = rig.camera.cy_px - rig.camera.f_px * np.tan(np.radians(rig.camera.pitch_deg))
    uv = np.array([[320.0, horizon_v - 5.0], [320.0, 0.0], [320.0, horizon_v + 5.0]])
    points, valid = image_to_ground(uv, calib.intrinsics(2), calib.camera_to_lidar(2), -rig.height_m)
    assert valid.tolist() == [False, False, True]
    assert np.isnan(points[:2]).all() and points[2, 0] > 30.0
    # batched over leading dimensions
    p2, v2 = image_to_ground(uv.reshape(1, 3, 2), calib.intrinsics(2), calib.camera_to_lidar(2), -rig.height_m)
    assert p2.shape == (1, 3, 3) and v2.shape == (1, 3)


def test_calib_lidar_to_camera_is_eq6_and_matches_P():
    rig = RigConfig()
    calib = calib_from_rig(rig)
    pts = np.random.default_rng(0).uniform(-30, 30, (50, 3))
    for k in range(4):
        cam = transform_points_h(calib.lidar_to_camera(k), pts)
        uv = cam[:, :2] / cam[:, 2:3] * rig.camera.f_px + [rig.camera.cx_px, rig.camera.cy_px]
        ref_uv, _ = calib.lidar_to_image(pts, k)
        np.testing.assert_allclose(uv, ref_uv, atol=1e-6)
        np.testing.assert_allclose(calib.camera_to_lidar(k) @ calib.lidar_to_camera(k), np.eye(4), atol=1e-12)


def transform_points_h(matrix, points):
    return points @ matrix[:3, :3].T + matrix[:3, 3]
