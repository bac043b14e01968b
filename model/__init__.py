"""The physics of stickslip (imports no viewer).

Subpackages, in the order the flow passes through them (docs/architecture.md):

* `description`: parameters (`Params`, the one place for every value), units, friction laws;
* `systems`: `build(params)` -> a frozen `System` (the reduced model, Eq. 9; the FD disc, Sec. 2.1);
* `integration`: the one RK4 (`rk4`), the `Simulator` and `simulate`, the step limit, the warm-up;
* `analysis`: equilibrium and eigenvalues, Floquet multipliers, spectra and regimes, FD modes;
* `ensemble`: many runs side by side in vector lanes, and the sweeps built on them.

`jit` says how every kernel is compiled and cached.
"""
