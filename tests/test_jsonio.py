"""roadside.jsonio: the one metrics-JSON writer."""

import json

import numpy as np

from roadside.jsonio import DIGITS, json_ready, write_json


def test_metrics_file_has_no_nan_and_plain_numbers(tmp_path):
    path = write_json(tmp_path / "m" / "detect2d.json",
                      {"ap50": float("nan"), "kitti_ap_r40": {"easy": np.float64(80.5)}, "rows": [float("inf")],
                       "n": np.int64(3), "curve": np.array([0.25, np.nan]), "ok": np.bool_(True)})
    assert json.loads(path.read_text()) == {"ap50": None, "kitti_ap_r40": {"easy": 80.5}, "rows": [None], "n": 3,
                                            "curve": [0.25, None], "ok": True}


def test_one_rounding_rule():
    assert json_ready(2 / 3) == round(2 / 3, DIGITS) and json_ready([np.float32(1e-9)]) == [0.0]
    assert json_ready({(1, 2): 1}) == {"(1, 2)": 1}
