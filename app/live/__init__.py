"""The live page and replay: the simulation session, the viser server, controls, scene and panels."""
