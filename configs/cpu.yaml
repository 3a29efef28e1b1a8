# Sized for a 2-core CPU machine: make reproduce runs the whole study in about 3 hours.
name: cpu
dataset:
  frames: 1200            # 12 scenarios x 100 frames: 800 train, 200 val, 200 test
  num_scenarios: 12
  val_scenarios: 2
  test_scenarios: 2
  record_every_steps: 20  # one frame per simulated second
# PointPillars: both variants (paper, roadside360) train under this one budget. roadside360 costs
# 0.38 s per frame and pass (batch 4, bf16 autocast, 2 shared cores; bench_pointpillars --train-steps):
# 12 epochs x 800 train frames is about an hour. The paper variant has twice the cells: about two.
pillars:
  train:
    epochs: 12
