"""The digital twin over the fused states (:mod:`roadside.detections.state`).

- :mod:`~roadside.twin.truth`, :mod:`~roadside.twin.synthetic`  ground truth per frame; synthetic scenes for tests
- :mod:`~roadside.twin.gain`         the measured fusion gain; :mod:`~roadside.twin.select` operating points on val
- :mod:`~roadside.twin.tracking`     the three systems tracked over 10 Hz sequences, TrackEval scores, val grid
- :mod:`~roadside.twin.lidar_noise`  the LiDAR boxes' centre noise by range, fitted for the tracker
- :mod:`~roadside.twin.errors`, :mod:`~roadside.twin.events`  why the twin misses; hand-overs and id switches
- :mod:`~roadside.twin.cases`, :mod:`~roadside.twin.views`, :mod:`~roadside.twin.figures`,
  :mod:`~roadside.twin.animate`  the frames that show the sensors' complementarity, Figs. 5 and 6, animations
"""
