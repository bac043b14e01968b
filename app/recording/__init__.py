"""Recordings: the Rerun logger, its file writer, the entity tree and blueprint, the reader."""
