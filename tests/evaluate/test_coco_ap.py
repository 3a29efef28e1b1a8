import contextlib
import io

import numpy as np
import pytest
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

from roadside.evaluate.coco_ap import coco_ap
from roadside.evaluate.evaluator import evaluate

from .helpers import labels_2d


def _random_set(seed: int, frames: int = 25, crowd_frac: float = 0.0):
    rng = np.random.default_rng(seed)
    gts, dets, scores, crowds = [], [], [], []
    for _ in range(frames):
        n = int(rng.integers(0, 12))
        xy = rng.uniform(0, 500, (n, 2))
        g = np.c_[xy, xy + rng.uniform(10, 120, (n, 2))]
        hit = rng.random(n) < 0.8
        found = g[hit] + rng.normal(0, 4, (int(hit.sum()), 4))
        xy2 = rng.uniform(0, 500, (int(rng.integers(0, 5)), 2))
        fps = np.c_[xy2, xy2 + rng.uniform(10, 100, (len(xy2), 2))]
        d = np.r_[found, fps]
        d[:, 2:] = np.maximum(d[:, 2:], d[:, :2] + 1)
        gts.append(g)
        dets.append(d)
        scores.append(rng.uniform(0, 1, len(d)))
        crowds.append(rng.random(n) < crowd_frac)
    return gts, dets, scores, crowds


def _pycocotools(gts, dets, scores, crowds):
    ds = {"images": [{"id": f + 1} for f in range(len(gts))], "categories": [{"id": 1}], "annotations": []}
    for f, (g, c) in enumerate(zip(gts, crowds)):
        for b, cc in zip(g, c):
            w, h = b[2] - b[0], b[3] - b[1]
            ds["annotations"].append({"id": len(ds["annotations"]) + 1, "image_id": f + 1, "category_id": 1,
                                      "bbox": [b[0], b[1], w, h], "area": w * h, "iscrowd": int(cc)})
    res = [{"image_id": f + 1, "category_id": 1, "bbox": [b[0], b[1], b[2] - b[0], b[3] - b[1]], "score": float(s)}
           for f, (d, sc) in enumerate(zip(dets, scores)) for b, s in zip(d, sc)]
    with contextlib.redirect_stdout(io.StringIO()):
        gt = COCO()
        gt.dataset = ds
        gt.createIndex()
        e = COCOeval(gt, gt.loadRes(res), "bbox")
        e.evaluate()
        e.accumulate()
        e.summarize()
    return e.stats[1] * 100, e.stats[0] * 100


@pytest.mark.parametrize("seed, crowd", [(0, 0.0), (1, 0.0), (2, 0.0), (3, 0.2), (4, 0.3)])
def test_matches_pycocotools(seed, crowd):
    gts, dets, scores, crowds = _random_set(seed, crowd_frac=crowd)
    ours = coco_ap(gts, dets, scores, crowds)
    ap50, ap = _pycocotools(gts, dets, scores, crowds)
    assert 20 < ours.ap50 < 100
    assert ours.ap50 == pytest.approx(ap50, abs=1e-4)
    assert ours.ap50_95 == pytest.approx(ap, abs=1e-4)


def test_max_dets_and_perfect():
    rng = np.random.default_rng(5)
    xy = rng.uniform(0, 2000, (150, 2))
    g = np.c_[xy, xy + 20]
    s = rng.uniform(0, 1, 150)
    perfect = coco_ap([g[:100]], [g[:100]], [s[:100]])
    assert perfect.ap50 == pytest.approx(100.0) and perfect.ap50_95 == pytest.approx(100.0)
    crowded = coco_ap([g], [g], [s])  # only the 100 best detections of a frame count
    assert crowded.recall[0] == pytest.approx(100 / 150)
    assert crowded.ap50 == pytest.approx(_pycocotools([g], [g], [s], [np.zeros(150, bool)])[0], abs=1e-4)
    assert np.isnan(coco_ap([np.zeros((0, 4))], [g[:3]], [np.ones(3)]).ap50)  # no ground truth: undefined
    with pytest.raises(ValueError, match="frame 0: 3 detection boxes but 2 scores"):
        coco_ap([g[:1]], [g[:3]], [np.ones(2)])


def test_evaluator_reports_the_same_coco_numbers():
    gts, dets, scores, crowds = _random_set(6)
    gt_labels = [labels_2d(g) for g in gts]
    pred_labels = [labels_2d(d, score=s) for d, s in zip(dets, scores)]
    ev = evaluate(gt_labels, pred_labels, "2d")
    ours = coco_ap(gts, dets, scores)
    assert ev.coco_ap50 == pytest.approx(ours.ap50) and ev.coco_ap50_95 == pytest.approx(ours.ap50_95)
    # DontCare rows become crowd regions
    with_dc = [labels_2d(np.r_[g, [[0, 0, 50, 50]]], ["Car"] * len(g) + ["DontCare"]) for g in gts]
    crowd = coco_ap([np.r_[g, [[0, 0, 50, 50]]] for g in gts], dets, scores,
                    [np.r_[np.zeros(len(g), bool), True] for g in gts])
    assert evaluate(with_dc, pred_labels, "2d").coco_ap50 == pytest.approx(crowd.ap50)
