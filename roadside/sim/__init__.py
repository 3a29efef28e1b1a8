"""SUMO side of the simulation: the intersection network, seeded demand, libsumo stepping, SUMO's own outputs."""
