"""The records the stages exchange, below every stage that makes or reads them.

- :mod:`~roadside.detections.boxes3d`  ``Detections3D``: what every LiDAR detector returns (Eq. (10) rows)
- :mod:`~roadside.detections.frames`   ``LidarDetections``, ``CameraDetections``, ``FrameDetections``: the fusion's
  inputs, from a live detector or from prediction folders
- :mod:`~roadside.detections.state`    ``TwinState``: the fused objects of one frame and its JSON-lines file

The fusion writes twin states and the twin reads them; neither imports the other to get the type.
"""
