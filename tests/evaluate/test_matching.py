import numpy as np

from roadside.evaluate.matching import frame_pairs, greedy_assign


def test_frame_pairs_cover_each_frame_block():
    ia, ib = frame_pairs(np.array([2, 0, 3]), np.array([2, 4, 1]))
    assert list(zip(ia.tolist(), ib.tolist())) == [(0, 0), (0, 1), (1, 0), (1, 1), (2, 6), (3, 6), (4, 6)]
    ia, ib = frame_pairs(np.array([0, 0]), np.array([3, 1]))
    assert ia.size == 0 and ib.size == 0


def test_greedy_order_and_rows():
    # frame A: queries 0, 1 both want candidate 0 (query 0 first); frame B: query 2 wants candidate 2
    q = np.array([0, 0, 1, 1, 2])
    c = np.array([0, 1, 0, 1, 2])
    step = np.array([0, 0, 1, 1, 0])
    order = np.lexsort((np.arange(5), q, step))
    active = np.array([[True, True, True], [False, True, True]])  # row 1: candidate 0 not usable
    a = greedy_assign(q[order], c[order], step[order], 3, 3, 2, cand_active=active)
    assert a.chosen.tolist() == [[0, 1, 2], [1, -1, 2]]
    assert a.taken.tolist() == [[True, True, True], [False, True, True]]


def test_value_thresholds_and_reusable_candidates():
    # two queries of one frame, one candidate that is reusable (a crowd region) with IoU 0.6
    q, c, step = np.array([0, 1]), np.array([0, 0]), np.array([0, 1])
    v = np.array([0.6, 0.8])
    a = greedy_assign(q, c, step, 2, 1, 2, pair_value=v, value_min=np.array([0.5, 0.7]), reusable=np.array([True]))
    assert a.chosen.tolist() == [[0, 0], [-1, 0]] and not a.taken.any()
