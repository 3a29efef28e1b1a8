"""The digital twin: its state per frame (:mod:`~roadside.twin.state`), the measured fusion gain
(:mod:`~roadside.twin.gain`), the frames that show the sensors' complementarity
(:mod:`~roadside.twin.cases`), its views (:mod:`~roadside.twin.views`, Figs. 5 and 6) and its
animation (:mod:`~roadside.twin.animate`)."""
