# Sized for a 2-core CPU machine: make reproduce runs the whole study in about 3 hours.
name: cpu
dataset:
  frames: 1200            # 12 scenarios x 100 frames: 800 train, 200 val, 200 test
  num_scenarios: 12
  val_scenarios: 2
  test_scenarios: 2
  record_every_steps: 20  # one frame per simulated second
fusion:                   # the paper keeps unmatched detections above a threshold it does not state
  lidar_threshold: 0.5
  camera_threshold: 0.5
