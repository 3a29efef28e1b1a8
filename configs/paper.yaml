# The paper's values (Tables 2 and 5). The dataclass defaults are the paper's, so every value below
# equals its default: the detect2d section only restates Table 5's camera column for the reader. Detectors train at the paper's budget (GPU sized):
# PointPillars lr 0.003, batch 4, 80 epochs (Table 5), for either variant (paper, roadside360).
name: paper
# Camera detector, Table 5 (YOLOv5 column) and the YOLOv5 section: 1 class, lr 0.01, batch 16, 300 epochs,
# image size 640, mosaic on. The paper does not name the model size; yolov5s is the YOLOv5 repository's default.
detect2d:
  model: yolov5s
  single_class: true
  train:
    imgsz: 640
    epochs: 300
    batch: 16
    lr0: 0.01
    mosaic: 1.0
# fusion: the defaults (thresholds 0.5 for unmatched detections; the paper states none).
# track: the defaults (the paper's twin has no tracker; roadside.config.track explains each value).
