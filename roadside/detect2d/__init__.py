"""The camera detector: YOLOv5 through the maintained ``ultralytics`` package, trained from scratch.

Modules, one job each:

- :mod:`~roadside.detect2d.offline`  ultralytics' offline mode, set up once before it is imported
- :mod:`~roadside.config.detect2d`   the ``detect2d`` profile section (Table 5 defaults)
- :mod:`~roadside.detect2d.dataset`  our KITTI tree as an ultralytics dataset view (symlinks, no copies)
- :mod:`~roadside.detect2d.model`    the network from its YAML; weights-only checkpoints
- :mod:`~roadside.detect2d.train`    resumable training, curve CSV, our checkpoints
- :mod:`~roadside.detect2d.runtime`  PyTorch FP32/BF16 and ONNX Runtime runners
- :mod:`~roadside.detect2d.predict`  letterbox, NMS, Eq. (8) rows, KITTI prediction files

Which YOLOv5 this is
--------------------
The paper describes the original, anchor-based YOLOv5 (ultralytics/yolov5, 2020-2021). The
maintained ``ultralytics`` package builds "YOLOv5" from ``cfg/models/v5/yolov5.yaml``, which keeps
the v5 backbone and neck but not the v5 head:

- **Focus** (the paper's first backbone block: space-to-depth slicing into 4x channels, then a conv)
  is gone: since YOLOv5 v6.0 the stem is one 6x6 stride-2 convolution, mathematically equivalent
  and faster to export. Ultralytics' v5 YAML has that stem (``Conv [64, 6, 2, 2]``).
- **CSP** survives as ``C3`` blocks (a CSP bottleneck with three convolutions), in backbone and neck,
  with SiLU activations, as in YOLOv5 v6.
- **SPP** (parallel 5/9/13 max-pools) is ``SPPF``: three serial 5x5 max-pools, the same receptive
  fields and outputs, computed faster.
- **FPN + PAN** neck: unchanged (upsample-concat top-down, then strided conv-concat bottom-up).
- **Anchors**: the original head predicts offsets to three anchor boxes per cell and scale, with an
  objectness score; "adaptive anchor computation" (AutoAnchor: k-means plus a genetic search over
  the training boxes) fits those anchors to the data, and targets go to anchors whose shape ratio
  is within 4x. Ultralytics' v5 family (the "YOLOv5u" models) uses instead the YOLOv8 head:
  anchor-free and decoupled (separate box and class branches per scale, no objectness), boxes as
  distances from the cell centre to the four sides, each a distribution over 16 bins (DFL), targets
  assigned by the task-aligned assigner, and loss = BCE (class) + CIoU + DFL. So there is no
  anchor computation to adapt: nothing in our runs corresponds to AutoAnchor.

In size the v5u models are a little larger than the originals (yolov5n: 2.5 M parameters, 7.1
GFLOPs at 640 fused, against 1.9 M and 4.5 GFLOPs), and ultralytics reports them more accurate
on COCO. Every model here is built from its YAML with random weights: nothing is downloaded.
"""
