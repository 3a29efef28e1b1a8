# The paper's values (Tables 2 and 5). The dataclass defaults are the paper's, so this profile
# overrides nothing: it exists to name them. Detectors train at the paper's budget (GPU sized):
# PointPillars lr 0.003, batch 4, 80 epochs (Table 5), for either variant (paper, roadside360).
name: paper
