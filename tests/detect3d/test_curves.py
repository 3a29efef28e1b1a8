"""roadside.detect3d.curves: val AP after each epoch, from a run's snapshots."""

import shutil

import pytest

from roadside.detect3d.curves import CURVE_FIGURES, curve_models, learning_curve
from roadside.detect3d.predict import PillarsDetector, cached_predictions, pillars_prediction_dir
from roadside.detect3d.report import score_predictions, xy_range_of
from roadside.detect3d.train import train
from tests.detect3d.conftest import small_profile


@pytest.fixture(scope="module")
def run(synthetic_kitti, tmp_path_factory):
    profile = small_profile(epochs=2, batch_size=2)
    return profile, train(profile, "roadside360", synthetic_kitti, tmp_path_factory.mktemp("curve"), progress=False)


def test_one_row_per_epoch_and_the_last_is_the_final_model(run, synthetic_kitti):
    profile, result = run
    rows = learning_curve(profile, result.run_dir, synthetic_kitti, "val", progress=False)
    assert [(r["variant"], r["steps"], r["epochs"]) for r in rows] == [("roadside360", 2, 1), ("roadside360", 4, 2)]
    for key in CURVE_FIGURES:
        assert all(key in r and f"{key}_0-30" in r and f"{key}_50-100" in r for r in rows)
    det = PillarsDetector.from_checkpoint(result.model_path, profile.detect3d.infer)
    pred = cached_predictions(det, synthetic_kitti, "val",
                              pillars_prediction_dir(result.model_path, profile.detect3d.infer, "val", synthetic_kitti),
                              progress=False)
    final = score_predictions(synthetic_kitti, pred, "val", profile.evaluate,
                              xy_range_of(det.variant.point_cloud_range))
    assert rows[-1]["ap3d_r40_iou07"] == final["ap3d_r40_iou07"]["overall"]
    # the second call re-scores the cached predictions: the same rows
    assert learning_curve(profile, result.run_dir, synthetic_kitti, "val", progress=False) == rows


def test_a_run_without_snapshots_is_its_final_model(run, tmp_path):
    _, result = run
    old = tmp_path / "old"
    old.mkdir()
    shutil.copy(result.model_path, old / "model.pt")
    assert curve_models(old) == [old / "model.pt"]
    with pytest.raises(FileNotFoundError, match="no snapshots/ and no model.pt"):
        curve_models(tmp_path / "empty")
