"""The LiDAR detectors: PointPillars in our own PyTorch, and the classical roadside baseline of Table 4.

Modules, the same names as :mod:`roadside.detect2d` for the same jobs (their settings are
:mod:`roadside.config.detect3d`, the ``detect3d:`` section of a profile):

- :mod:`~roadside.detect3d.pointpillars`  the network and its parts: ops, anchors, coder, targets, model, loss, data
- :mod:`~roadside.detect3d.train`         budgets, resumable training, checkpoints (``weights_only``), ``ensure_trained``
- :mod:`~roadside.detect3d.predict`       ``PillarsDetector`` (sweep -> ``Detections3D``), prediction files and their cache
- :mod:`~roadside.detect3d.baseline`      road-plane fit, clustering and L-shape boxes (no learning)
- :mod:`~roadside.detect3d.speed`         sweeps per second of a detector on a set number of torch threads
- :mod:`~roadside.detect3d.report`        AP in and beyond each detector's field, metrics JSON, Tables 4 and 5
- :mod:`~roadside.detect3d.curves`        learning curves: val AP of a run's per-epoch snapshots
- :mod:`~roadside.detect3d.runtime`       inference backends (PyTorch, OpenVINO FP32/BF16/INT8) behind ``PillarsDetector``

Every detector returns :class:`roadside.detections.boxes3d.Detections3D`.
"""
