"""Matplotlib views shared by the notebooks and the twin: maps, images with boxes, bird's-eye views."""
