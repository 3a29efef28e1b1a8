# Sized for a 2-core CPU machine: make reproduce runs the whole study in about 3 hours.
name: cpu
dataset:
  frames: 1200            # 12 scenarios x 100 frames: 800 train, 200 val, 200 test
  num_scenarios: 12
  val_scenarios: 2
  test_scenarios: 2
  record_every_steps: 20  # one frame per simulated second
# Camera detector: YOLOv5n (the smallest v5) at the paper's image size, trained for the issue's budget of one
# hour (time_hours: ultralytics fits the epochs and the lr schedule to it after timing the first epoch).
# Measured here: ~0.63 s per 640 px training image for yolov5n on 2 cores, so 800 train frames x 4 cameras
# take ~35 min per epoch. Inference in BF16 on AMX CPUs (precision auto), rectangular 640x480, 4 cameras a batch.
detect2d:
  model: yolov5n
  train:
    imgsz: 640
    epochs: 30
    time_hours: 1.0
    batch: 16
    warmup_epochs: 0.5
    close_mosaic: 1
    patience: 30
    workers: 0
    device: cpu
  infer:
    imgsz: 640
    precision: auto
fusion:                   # the paper keeps unmatched detections above a threshold it does not state
  lidar_threshold: 0.5
  camera_threshold: 0.5
# PointPillars: both variants train under one budget, timed: make reproduce must stay within 3 hours
# with YOLO's hour and the simulation, so roadside360 gets 50 minutes and the paper variant (twice the
# cells per sweep, so about 4x fewer steps) 25. train() times a few steps first and plans the steps that
# fit (epochs is the cap); the one-cycle schedule spans exactly those steps.
pillars:
  train:
    threads: 1            # beside another job, 2 torch threads wait on each other: 7 s a step, against 1.3 s on 1
    epochs: 40
    minutes:
      roadside360: 50
      paper: 25
