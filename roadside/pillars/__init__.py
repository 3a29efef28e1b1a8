"""PointPillars (Lang et al., CVPR 2019) in plain PyTorch for the roadside LiDAR, CPU and GPU.

One job per module: ``config`` (variants and budgets), ``ops`` (pillar building, the 9-feature
encoding, scatter, rotated BEV NMS), ``anchors``, ``coder`` (box encoding), ``targets`` (anchor
assignment), ``model`` (PFN, backbone, SSD head), ``loss``, ``data`` (frames through
``roadside.kitti.dataset.KittiDataset`` with augmentation), ``train``, ``predict`` (the inference API; its
detections are ``roadside.detections3d.Detections3D``, which gives Eq. (10) rows and writes KITTI
prediction files), ``synthetic`` (analytic ray-cast sweeps for tests and benchmarks).
"""
