"""Classes of the fused objects (beyond the paper): which sensor's class a matched pair should take, measured.

With pedestrians and cyclists among the detectors' classes, the LiDAR and the camera can name different
classes for one matched pair. :func:`class_confusion` fuses every frame, matches the matched pairs to the
ground truth (BEV centres within ``fusion.gain.centre_distance_m``, greedy by score: the twin's own
matching, :func:`roadside.twin.gain.match_frames`) and counts, for each pair that found an object, the
object's true class against three guesses: the LiDAR's class, the camera's and the fused object's
(:func:`roadside.fusion.fuse.matched_type` under ``fusion.matched_class``). :func:`choose_matched_class`
takes the rule with the highest fused class accuracy on the val split (ties: the first of
:data:`~roadside.config.fusion.MATCHED_CLASS_SOURCES`), and writes its grid; the test split is then only
reported.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from roadside.config.fusion import MATCHED_CLASS_SOURCES, FusionConfig
from roadside.config.rig import RigConfig
from roadside.detections.frames import FrameDetections
from roadside.fusion.fuse import class_of, fuse_frame
from roadside.fusion.sensors import SensorGeometry
from roadside.kitti.calib import Calib
from roadside.twin.gain import match_frames
from roadside.twin.truth import FrameTruth

#: The classes of the confusion matrices, in order: the paper's vehicle, then the road users.
CLASSES = ("vehicle", "Pedestrian", "Cyclist")
#: The three guesses counted: each sensor's class and the fused object's.
GUESSES = ("lidar", "camera", "fused")


@dataclass(frozen=True)
class ClassConfusion:
    """Counts of true class (rows, :data:`CLASSES`) against guessed class (columns) per guess of :data:`GUESSES`.

    Attributes:
        matrices: guess -> ``(C, C)`` int counts over the matched pairs that found an object.
        pairs: matched pairs fused; found: of them, those that found an object; disagree: those whose two
            sensors named different classes.
    """

    matrices: dict[str, np.ndarray]
    pairs: int
    found: int
    disagree: int

    def accuracy(self, guess: str) -> float:
        """Share of found pairs whose ``guess`` class is the true one, percent (NaN without any).

        >>> m = np.array([[8, 1, 0], [0, 1, 0], [0, 0, 0]])
        >>> ClassConfusion({"fused": m}, 10, 10, 1).accuracy("fused")
        90.0
        """
        m = self.matrices[guess]
        return float(100.0 * np.trace(m) / m.sum()) if m.sum() else float("nan")

    def rows(self) -> list[dict]:
        """One row per guess and true class: the counts per guessed class, as table rows."""
        out = []
        for guess in GUESSES:
            for i, true in enumerate(CLASSES):
                out.append({"guess": guess, "true_class": true,
                            **{f"as_{c}": int(self.matrices[guess][i, j]) for j, c in enumerate(CLASSES)}})
        return out


def _index(name: str) -> int:
    c = class_of(name)
    return CLASSES.index(c) if c in CLASSES else -1


def class_confusion(truths: Sequence[FrameTruth], detections: Sequence[FrameDetections], calibs: Sequence[Calib],
                    rig: RigConfig, config: FusionConfig) -> ClassConfusion:
    """Fuse every frame under ``config`` and count the classes of its matched pairs (module docstring).

    Args:
        truths, detections, calibs: per frame, as :func:`roadside.twin.gain.load_split` gives them.
        rig: the rig. config: the fusion (its ``matched_class`` decides the fused guess).
    """
    mats = {g: np.zeros((len(CLASSES), len(CLASSES)), dtype=np.int64) for g in GUESSES}
    pairs = found = disagree = 0
    states, picks = [], []
    for t, d, c in zip(truths, detections, calibs):
        st = fuse_frame(d.lidar, d.cameras, SensorGeometry.of(c, rig), config, t.frame_id, t.time_s)
        m = np.flatnonzero(st.sources == "matched")
        states.append((st.boxes[m], st.scores[m]))
        picks.append([(str(d.lidar.types[st.lidar_index[i]]), str(d.cameras[st.cameras[i]].types[st.camera_index[i]]),
                       str(st.types[i])) for i in m])
    matches = match_frames([b for b, _ in states], [s for _, s in states], [t.boxes for t in truths],
                           [np.ones(len(t.boxes), dtype=bool) for t in truths], "centre", config.gain)
    for t, fm, guesses in zip(truths, matches, picks):
        pairs += len(guesses)
        for g_row, (lidar, camera, fused) in zip(fm.det_gt, guesses):
            disagree += class_of(lidar) != class_of(camera)
            true = _index(str(t.types[g_row])) if g_row >= 0 else -1
            if true < 0:
                continue
            found += 1
            for guess, name in zip(GUESSES, (lidar, camera, fused)):
                j = _index(name)
                if j >= 0:
                    mats[guess][true, j] += 1
    return ClassConfusion(mats, pairs, found, disagree)


def choose_matched_class(truths: Sequence[FrameTruth], detections: Sequence[FrameDetections],
                         calibs: Sequence[Calib], rig: RigConfig, config: FusionConfig) -> tuple[str, list[dict]]:
    """The ``matched_class`` rule with the highest fused class accuracy on these (val) frames, and the grid as
    rows (rule, accuracy in percent, pairs found, pairs whose sensors disagree)."""
    grid = []
    for source in MATCHED_CLASS_SOURCES:
        conf = class_confusion(truths, detections, calibs, rig, dataclasses.replace(config, matched_class=source))
        grid.append({"matched_class": source, "fused_class_accuracy": round(conf.accuracy("fused"), 3),
                     "found_pairs": conf.found, "disagreeing_pairs": conf.disagree})
    best = max(grid, key=lambda r: (np.nan_to_num(r["fused_class_accuracy"], nan=-1.0),
                                    -MATCHED_CLASS_SOURCES.index(r["matched_class"])))
    return best["matched_class"], grid
