"""The live and replay pages' panels: readouts, plots, the
Campbell and Bifurcation tabs, and what they read."""
