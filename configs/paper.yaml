# The paper's values (Tables 2 and 5). The dataclass defaults are the paper's, so this profile
# overrides nothing: it exists to name them. Detectors train at the paper's budget (GPU sized).
name: paper
# fusion: the defaults (thresholds 0.5 for unmatched detections; the paper states none).
