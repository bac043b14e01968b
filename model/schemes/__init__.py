"""Numerical schemes: Runge-Kutta tableaus and the compiled step and chunk builders that every
model's kernels are made of (below the systems, which hand them their equations)."""
