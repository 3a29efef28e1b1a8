"""The paper's published values, as data, so notebooks can put them beside ours.

Wang Y, Chen Y, Zheng L. 2025. Digital twin intersection based on roadside multi-sensor data
fusion. Digital Transportation and Safety 4(4): 242-250. doi:10.48130/dts-0025-0023.

Tables 3 and 4 (2D and 3D detector comparisons) survive in our copy of the text only as their
captions; their rows are not reproduced here, and our remakes of them compare detectors on our
own data instead.
"""

from __future__ import annotations

CITATION = ("Wang Y, Chen Y, Zheng L. 2025. Digital twin intersection based on roadside multi-sensor data fusion. "
            "Digital Transportation and Safety 4(4): 242-250. doi:10.48130/dts-0025-0023")

#: Table 1: common sensors in road infrastructure sensing systems.
TABLE_1 = [
    {"type": "Geomagnetic coil", "advantage": "Fast response time, cost-effective",
     "disadvantage": "Difficult to maintain, accuracy sensitive", "principle": "Electromagnetic induction",
     "main application": "Detecting the presence, passage of vehicles",
     "deployment location": "0.2-0.4 m deep from the road surface"},
    {"type": "Infrared sensors", "advantage": "High precision", "disadvantage": "Low resolution, short distance",
     "principle": "Infrared reflectance", "main application": "Night vision, infrared imaging",
     "deployment location": "Signal arm, building above 3 m"},
    {"type": "Fisheye camera", "advantage": "Large detection range, high picture quality",
     "disadvantage": "Highly expensive with distortion problems", "principle": "Image recognition technology",
     "main application": "Safety monitoring", "deployment location": "Signal arm, street lamp post, 3-5 m"},
    {"type": "LiDAR", "advantage": "3D information available, high accuracy",
     "disadvantage": "Slow processing, high costs", "principle": "Laser beam reflection",
     "main application": "Depth information perception, 3D reconstruction",
     "deployment location": "Signal arm, street lamp post, 1.5-2.5 m"},
    {"type": "Camera", "advantage": "Wide range, rich textures, low prices",
     "disadvantage": "Light-sensitive, blurriness under high-speed", "principle": "Image recognition technology",
     "main application": "Path and object recognition", "deployment location": "Signal arm, street lamp post, 2.5-5 m"},
]

#: Table 2: sensor parameters (name, the paper's value, unit, description).
TABLE_2 = [
    ("LiDAR", "channels", 64, "", "Number of lasers"),
    ("LiDAR", "height", 3.17, "m", "Height with respect to the road surface"),
    ("LiDAR", "range", 100, "m", "Maximum distance to measure/ray-cast"),
    ("LiDAR", "rotation frequency", 20, "Hz", "LiDAR rotation frequency"),
    ("LiDAR", "points per second", 500_000, "", "Number of points"),
    ("LiDAR", "upper FOV", 5, "deg", "Angle of the highest laser beam"),
    ("LiDAR", "lower FOV", -35, "deg", "Angle of the lowest laser beam"),
    ("LiDAR", "noise stddev", 0.01, "m", "Standard deviation of the noise model of a point"),
    ("LiDAR", "drop-off rate", 0.20, "", "General proportion of points randomly dropped"),
    ("LiDAR", "drop-off intensity limit", 0.8, "", "Intensity above which points are exempt from drop-off"),
    ("Camera", "FOV", 90, "deg", "Horizontal field of view"),
    ("Camera", "focal length", 360, "px", "Optical characteristics of camera lenses"),
    ("Camera", "principal point", (320, 240), "px", "Image centre coordinates"),
    ("Camera", "resolution", (640, 480), "px", "Image size"),
]

#: Table 5: hyper-parameters of the two detectors.
TABLE_5 = {
    "PointPillars": {"range_m": (0.0, -39.68, -3.0, 69.12, 39.68, 1.0), "voxel_size_m": (0.16, 0.16, 4.0),
                     "num_classes": 1, "lr": 0.003, "batch_size": 4, "epochs": 80},
    "YOLOv5": {"range_m": None, "voxel_size_m": None, "num_classes": 1, "lr": 0.01, "batch_size": 16, "epochs": 300},
}

#: Headline results of the paper (percent; fusion shown on one frame only).
RESULTS = {
    "yolov5_map_percent": 90.0,        # "YOLOv5 achieved an mAP exceeding 90%"
    "pointpillars_map_percent": 60.0,  # "PointPillars mAP reached about 60%"
    "pointpillars_fps_gpu_tensorrt": 62.0,
    "fig5_vehicles": 13, "fig5_matched": 11, "fig5_camera_only": 2,
}


def compare_table_2(rig) -> list[dict]:
    """Table 2 beside our rig (``RigConfig``): one row per parameter with the paper's value and ours."""
    lidar, cam = rig.lidar, rig.camera
    ours = {
        "channels": lidar.channels, "height": rig.height_m, "range": lidar.range_m,
        "rotation frequency": lidar.rotation_hz, "points per second": lidar.points_per_second,
        "upper FOV": lidar.upper_fov_deg, "lower FOV": lidar.lower_fov_deg, "noise stddev": lidar.noise_stddev_m,
        "drop-off rate": lidar.dropoff_rate, "drop-off intensity limit": lidar.dropoff_intensity_limit,
        "FOV": cam.hfov_deg, "focal length": round(cam.f_px, 3), "principal point": (cam.cx_px, cam.cy_px),
        "resolution": (cam.width_px, cam.height_px),
    }
    rows = []
    for sensor, name, paper_value, unit, description in TABLE_2:
        ours_value = ours[name]
        same = ours_value == paper_value or (isinstance(paper_value, tuple) and tuple(ours_value) == paper_value)
        rows.append({"sensor": sensor, "parameter": name, "unit": unit, "paper": paper_value, "ours": ours_value,
                     "same": "yes" if same else "no", "description": description})
    return rows
