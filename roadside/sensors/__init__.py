"""Sensors of the rig: four pyrender cameras and an open3d ray-cast LiDAR, on the same meshes."""
