"""Late fusion of the paper: LiDAR 3D boxes and camera 2D boxes -> one list of twin objects per frame.

Modules, one job each:

* :mod:`roadside.fusion.associate`: Eqs. (5)-(6): LiDAR centres into each image, containment in the
  2D boxes, the one-to-one assignment.
* :mod:`roadside.fusion.lift`: camera-only objects onto the road plane, default size, yaw prior,
  the cross-camera merge.
* :mod:`roadside.fusion.fuse`: :func:`fuse_frame`, the whole strategy -> :class:`~roadside.detections.state.TwinState`.

Its settings are :class:`roadside.config.fusion.FusionConfig` (the ``fusion:`` section of a profile);
its inputs are the records of :mod:`roadside.detections.frames` (a live detector's or read from
prediction folders) and its output :class:`~roadside.detections.state.TwinState`, both below it.
"""
