import numpy as np

from roadside.fusion.associate import assign, associate_camera, centre_closeness, containment, project_centres
from tests.fusion.helpers import CALIB, GEOM, box_on_arm, image_boxes


def test_projected_centre_is_inside_its_own_2d_box_for_every_camera():
    for k in range(4):
        boxes = np.stack([box_on_arm(k, d, lat) for d, lat in [(10, -1.75), (25, 1.75), (60, 5.25)]])
        bbox, seen = image_boxes(boxes, k)
        assert seen.all()
        match, uv, depth = associate_camera(boxes, bbox, np.full(3, 0.9), GEOM.cameras[k])
        assert match.tolist() == [0, 1, 2]
        assert np.all(depth > 0)


def test_projection_is_eq6_then_eq5():
    box = box_on_arm(2, 20.0, 0.0)  # camera 2 looks along the LiDAR's +x, pitched down 10 degrees
    uv, depth = project_centres(box[None], GEOM.cameras[2])
    ref_uv, ref_depth = CALIB.lidar_to_image(box[None, :3], 2)  # Eq. (1) through P_2
    np.testing.assert_allclose(uv, ref_uv, atol=1e-9)
    np.testing.assert_allclose(depth, ref_depth, atol=1e-9)
    assert abs(uv[0, 0] - 320.0) < 1e-6  # on the optical axis' vertical plane


def test_two_candidate_boxes_go_to_the_higher_2d_score():
    cand = np.array([[True, True]])
    assert assign(cand, np.array([0.6, 0.9]), np.full((1, 2), 0.5)).tolist() == [1]
    assert assign(cand, np.array([0.9, 0.6]), np.full((1, 2), 0.5)).tolist() == [0]
    # equal scores: the box whose centre is nearer the projected point
    assert assign(cand, np.array([0.8, 0.8]), np.array([[0.2, 0.9]])).tolist() == [1]


def test_optimal_assignment_matches_as_many_as_possible():
    # LiDAR 0 fits boxes 0 and 1; LiDAR 1 fits only box 0 (the higher-scoring one): both must match
    cand = np.array([[True, True], [True, False]])
    assert assign(cand, np.array([0.95, 0.5]), np.ones((2, 2))).tolist() == [1, 0]
    assert assign(np.zeros((3, 0), dtype=bool), np.zeros(0), np.zeros((3, 0))).tolist() == [-1, -1, -1]


def test_centre_behind_the_camera_never_matches():
    # a box behind camera 2 (on camera 0's arm) projects through the pinhole onto a pixel of image 2
    behind = box_on_arm(0, 20.0, 0.0)
    uv, depth = project_centres(behind[None], GEOM.cameras[2])
    assert depth[0] < 0
    full = np.array([[-1e6, -1e6, 1e6, 1e6]])  # a box containing every pixel
    assert not containment(uv, depth, full)[0, 0]
    match, _, _ = associate_camera(behind[None], full, np.array([0.9]), GEOM.cameras[2])
    assert match.tolist() == [-1]


def test_one_2d_box_two_lidar_boxes_the_visible_one_wins():
    near = box_on_arm(2, 15.0, -1.75, size=(8.25, 2.45, 3.4))  # a truck ...
    far = box_on_arm(2, 25.0, -1.75)  # ... and a car right behind it, hidden by it
    bbox, _ = image_boxes(near[None], 2)
    cand = containment(*project_centres(np.stack([near, far]), GEOM.cameras[2]), bbox)
    assert cand[:, 0].tolist() == [True, True]  # both centres are inside the truck's box
    match, _, _ = associate_camera(np.stack([far, near]), bbox, np.array([0.9]), GEOM.cameras[2])
    assert match.tolist() == [-1, 0]  # the centre nearer the box's middle takes it; the other stays unmatched


def test_closeness_is_one_at_the_centre_and_zero_at_corners():
    c = centre_closeness(np.array([[5.0, 5.0], [0.0, 0.0], [20.0, 20.0]]), np.array([[0.0, 0, 10, 10]]))
    np.testing.assert_allclose(c[:, 0], [1.0, 0.0, 0.0])
