"""PointPillars (Lang et al., CVPR 2019) in plain PyTorch for the roadside LiDAR, CPU and GPU: the network's parts.

One job per module: ``ops`` (pillar building, the 9-feature encoding, scatter, rotated BEV NMS),
``anchors``, ``coder`` (box encoding), ``targets`` (anchor assignment), ``model`` (PFN, backbone,
SSD head), ``loss``, ``data`` (frames through :class:`roadside.kitti.dataset.KittiDataset` with
augmentation), ``synthetic`` (analytic ray-cast sweeps for tests and benchmarks). Training,
inference, speed and the report sit one level up, in :mod:`roadside.detect3d`; the variants and
budgets in :mod:`roadside.config.detect3d`.
"""
