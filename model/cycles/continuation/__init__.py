"""Continuation of the stick-slip limit cycles in the disc speed v (issue 14; docs/continuation.md)."""
