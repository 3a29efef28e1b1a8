"""The twin in time: multi-object tracking of the fused twin states (our addition; the paper's twin has none).

One job per module, bottom to top:

* :mod:`~roadside.track.motion`     the constant-velocity Kalman filter of all tracks at once (BEV, world frame)
* :mod:`~roadside.track.noise`      measurement covariance per source (LiDAR isotropic, camera-only along the ray)
* :mod:`~roadside.track.associate`  gated optimal assignment (``scipy.optimize.linear_sum_assignment``)
* :mod:`~roadside.track.tracker`    track management: ``Tracker(config, geometry).update(state) -> state``
"""
