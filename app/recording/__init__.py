"""Recordings: the Rerun logger, its file writer, the entity tree and blueprint, the reader.

Rerun's file writer logs a write failure as several lines of its own; the writer reports it in one
line (RecordingWriteError). rerun_bindings reads RUST_LOG when first imported, so it is set here,
before any module of this room imports rerun (a user's RUST_LOG wins); a command that imports
rerun itself imports this room first.
"""

import os

os.environ.setdefault("RUST_LOG", "warn,re_log_encoding::rrd=off,re_sdk::recording_stream=off")
