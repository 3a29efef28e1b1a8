# Sized for a 2-core CPU machine: make reproduce runs the whole study in about 3 hours.
name: cpu
dataset:
  num_scenarios: 12
  val_scenarios: 2
  test_scenarios: 2
