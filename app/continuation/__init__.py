"""Continuation: `stickslip continue`, its tasks, outputs and recording."""
