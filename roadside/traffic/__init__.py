"""What a traffic engineer reads off the twin: turning movements, queues and speeds, from the tracks and from SUMO.

=================  =========================================================================================
``lanes``          :class:`RoadMap`: world points map-matched to SUMO's vehicle lanes (edge, position, stop line)
``vehicles``       SUMO's fcd vehicles as boxes (vType sizes), and as a perfect tracker's states
``movements``      left / through / right / U-turn per approach, twin tracks vs SUMO's fcd, flows, APE
``queues``         queue length per approach in metres and vehicles: E2's jam rule on the tracks vs SUMO's E2
``speeds``         matched speed error (RMSE), per-approach speed distributions, stops per vehicle
``report``         :func:`measure_traffic` over a sequence set's sequences, ``traffic.json`` and table rows
=================  =========================================================================================

Every measure is computed the same way on both sides, so SUMO's vehicles given as perfect tracks
(:func:`roadside.traffic.vehicles.perfect_states`) reproduce SUMO's own numbers (the tests check this).
"""
