"""Periodic orbits: Floquet multipliers of a stick-slip cycle and the continuation of the cycles
in v (above the ensemble, whose lanes run their perturbed flows)."""
