"""Sweeps: the `stickslip sweep` command line, its outputs and where its jobs run (serial or Dask)."""
