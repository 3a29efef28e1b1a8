"""KITTI files: calibration, labels, per-frame metadata and the dataset writer. Every reader lives here."""
