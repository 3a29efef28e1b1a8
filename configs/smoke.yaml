# CI-sized: a few frames end to end, minutes in all. Numbers from it are not results.
name: smoke
traffic:
  arm_length_m: 120
dataset:
  frames: 18
  num_scenarios: 3
  val_scenarios: 1
  test_scenarios: 1
  warmup_s: 40
  record_every_steps: 20
# PointPillars: a couple of steps on a few frames, to exercise the path end to end (not a result).
pillars:
  train:
    epochs: 2
    batch_size: 2
    max_train_frames: 8
