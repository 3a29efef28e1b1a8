# Sized for a 2-core CPU machine: make reproduce runs the whole study in about 3 hours.
name: cpu
dataset:
  num_scenarios: 12
  val_scenarios: 2
  test_scenarios: 2
# PointPillars: both variants (paper, roadside360) train under this one budget. About 0.3 s per frame
# and pass (batch 4, bf16 autocast, 2 cores, roadside360): 12 epochs x 1000 frames is about an hour.
pillars:
  train:
    epochs: 12
    max_train_frames: 1000
