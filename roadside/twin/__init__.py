"""The digital twin over the fused states (:mod:`roadside.detections.state`): the measured fusion gain
(:mod:`~roadside.twin.gain`), the frames that show the sensors' complementarity
(:mod:`~roadside.twin.cases`), its views (:mod:`~roadside.twin.views`, Figs. 5 and 6) and its
animation (:mod:`~roadside.twin.animate`)."""
