"""Configuration: frozen dataclasses with the paper's values as defaults, loaded from YAML profiles.

One module per section of a profile (``configs/<name>.yaml``), all at the bottom of the package so
that every layer can take its own section without importing the layer that uses another:

* :mod:`~roadside.config.check`     ``ConfigError`` and the range check every section calls
* :mod:`~roadside.config.schema`    YAML values to frozen dataclasses (checked types), back to plain data, fingerprints
* :mod:`~roadside.config.rig`       ``rig:`` the pole, LiDAR and cameras of Table 2
* :mod:`~roadside.config.data`      ``traffic:``, ``dataset:``, ``labels:`` what the recorded data depends on
* :mod:`~roadside.config.detect2d`  ``detect2d:`` YOLO (Table 5 defaults): ``Train2DConfig``, ``Infer2DConfig``
* :mod:`~roadside.config.detect3d`  ``detect3d:`` PointPillars variants and budgets: ``Train3DConfig``, ``Infer3DConfig``
* :mod:`~roadside.config.evaluate`  ``evaluate:`` the KITTI / COCO protocol settings
* :mod:`~roadside.config.fusion`    ``fusion:`` late-fusion thresholds and the gain study
* :mod:`~roadside.config.track`     ``track:`` the multi-object tracker over the twin states
* :mod:`~roadside.config.sequences` ``sequences:`` continuous recordings of unseen scenarios (val, test)
* :mod:`~roadside.config.study`     ``study:`` studies beyond the paper: the sensor placement grid (``PlacementConfig``),
  the placements whose detectors are trained (``PlacementDetectorsConfig``) and the road-user detectors
  (``RoadUserDetectorsConfig``)
* :mod:`~roadside.config.conditions` ``conditions:`` rain, fog and night: sensor models and condition test sets
* :mod:`~roadside.config.explore`   ``explore:`` the interactive twin explorer's page and live stream
* :mod:`~roadside.config.profile`   ``Profile`` (all sections) and ``load_profile``

The names used everywhere are importable from the package itself::

    >>> from roadside.config import load_profile
    >>> load_profile("paper").rig.camera.width_px
    640
"""

from roadside.config.check import ConfigError
from roadside.config.data import DatasetConfig, LabelConfig, TrafficConfig, VehicleMix
from roadside.config.profile import Profile, load_profile, profile_path
from roadside.config.rig import CameraConfig, LidarConfig, RigConfig
from roadside.config.schema import fingerprint, from_dict, to_dict
from roadside.config.sequences import SequenceConfig
from roadside.config.study import PlacementConfig, PlacementDetectorsConfig, RoadUserDetectorsConfig, StudyConfig

__all__ = [
    "CameraConfig", "ConfigError", "DatasetConfig", "LabelConfig", "LidarConfig", "PlacementConfig",
    "PlacementDetectorsConfig", "Profile", "RoadUserDetectorsConfig", "RigConfig", "SequenceConfig", "StudyConfig", "TrafficConfig", "VehicleMix",
    "fingerprint", "from_dict", "load_profile", "profile_path", "to_dict",
]
