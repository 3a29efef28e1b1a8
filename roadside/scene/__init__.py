"""The 3D world of the intersection (trimesh): roads from SUMO, city blocks, furniture, vehicles."""
