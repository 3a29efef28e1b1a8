"""roadside: a digital-twin intersection from roadside LiDAR and cameras.

The pipeline runs one way: simulate (SUMO + trimesh + pyrender + open3d) -> export (KITTI)
-> detect (YOLOv5, PointPillars) -> evaluate (KITTI AP) -> fuse (late fusion) -> twin.
"""

__version__ = "0.1.0"
