from roadside.config import CameraConfig, RigConfig
from roadside.paper import TABLE_1, compare_table_2


def test_table_1_has_the_five_sensors():
    assert [r["type"] for r in TABLE_1] == ["Geomagnetic coil", "Infrared sensors", "Fisheye camera", "LiDAR", "Camera"]


def test_table_2_comparison_flags_only_the_focal_length():
    rows = compare_table_2(RigConfig())
    differ = [r["parameter"] for r in rows if r["same"] == "no"]
    assert differ == ["focal length"]
    focal = next(r for r in rows if r["parameter"] == "focal length")
    assert focal["paper"] == 360 and focal["ours"] == 320


def test_table_2_comparison_follows_the_rig():
    rig = RigConfig(height_m=5.0, camera=CameraConfig(focal_px=360.0))
    rows = {r["parameter"]: r for r in compare_table_2(rig)}
    assert rows["height"]["same"] == "no" and rows["focal length"]["same"] == "yes"
