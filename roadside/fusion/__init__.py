"""Late fusion of the paper: LiDAR 3D boxes and camera 2D boxes -> one list of twin objects per frame.

Modules, one job each:

* :mod:`roadside.fusion.config`: :class:`FusionConfig`, the ``fusion:`` section of a profile.
* :mod:`roadside.fusion.detections`: the two inputs as data (:class:`LidarDetections`,
  :class:`CameraDetections`) and their readers from prediction folders.
* :mod:`roadside.fusion.associate`: Eqs. (5)-(6): LiDAR centres into each image, containment in the
  2D boxes, the one-to-one assignment.
* :mod:`roadside.fusion.lift`: camera-only objects onto the road plane, default size, yaw prior,
  the cross-camera merge.
* :mod:`roadside.fusion.fuse`: :func:`fuse_frame`, the whole strategy -> :class:`~roadside.twin.state.TwinState`.

Like :mod:`roadside.evaluate`, nothing is imported here at load time (``roadside.config`` imports
:mod:`roadside.fusion.config`).
"""
