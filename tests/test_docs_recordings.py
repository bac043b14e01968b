"""docs/recordings.md lists every entity the logger writes."""

from __future__ import annotations

from pathlib import Path

from stickslip.app.recording.layout import DISC_FIELD, ENTITIES, PHASE, SCENE_DISC, SCENE_PADS, SPECTRA

DOC = (Path(__file__).resolve().parents[1] / "docs" / "recordings.md").read_text()


def test_every_entity_is_documented() -> None:
    names = (
        [e for e, _, _ in ENTITIES] + [e for e, _ in SPECTRA] + [PHASE, DISC_FIELD, SCENE_DISC, *SCENE_PADS]
    )
    missing = [n for n in names if f"`{n}`" not in DOC]
    assert not missing
