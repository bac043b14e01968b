"""The live scene's disc colours on a real viser server fed a real v = 1 run: the mode's W shows.

At v = 1 the reduced model's |W| peaks at ~4e-5 h, under the recording's fixed colour floor (5e-5 h),
so a scale with that floor left the page's disc pale (issue 24). The page's scale follows the run's own
recent peak: the sectors reach the palette's strong ends every stick-slip cycle, and a disc at rest
stays neutral (round-off is not coloured).
"""

from __future__ import annotations

import numpy as np
import pytest

import stickslip as s
from stickslip.app import brake as brk
from stickslip.app.live.scene.view import FRAME_HZ, SceneView, linear_rgb
from stickslip.app.live.server import serve
from stickslip.model.systems.layout import CH, N_CH


@pytest.fixture(scope="module")
def server():
    srv = serve("127.0.0.1", 0)
    yield srv
    srv.stop()


def _strength(colours: np.ndarray) -> float:
    """How far the most coloured sector lies from neutral: |red - blue| / the palette's largest (both
    as the linear values the batched mesh takes, `linear_rgb`)."""
    c = np.asarray(colours, dtype=float)
    pal = linear_rgb(np.asarray(brk.DIVERGING, dtype=np.uint8)).astype(float)
    return float(np.abs(c[:, 0] - c[:, 2]).max() / np.abs(pal[:, 0] - pal[:, 2]).max())


def test_v1_mode_colours_the_disc_and_the_legend_states_the_scale(server) -> None:
    r = s.simulate(s.Params(v=1.0), t_end=30.0, sample_every=50)
    rows = r.trace[r.trace[:, CH["t"]] > 20.0]
    assert np.abs(rows[:, CH["M"]]).max() < brk.W_SCALE_FLOOR  # the case the fixed floor left pale
    view = SceneView(server, s.Params(v=1.0))
    step = max(1, round(len(rows) / (FRAME_HZ * 10.0)))  # 10 time units at 30 frames each, as at rate 1
    strengths = []
    for row in rows[::step]:
        view.update(row, None, None, "")
        strengths.append(_strength(view.sectors.batched_colors))
    late = np.array(strengths[len(strengths) // 2 :])  # once the scale has followed the run's peak
    # the mode's peaks reach the palette's ends, and the disc is strongly coloured most of the cycle:
    # median 0.98 here; 0.73 with the fixed floor (the page's light tints)
    assert late.max() > 0.9
    assert np.median(late) > 0.85
    legend = view.legend.content
    assert "h = ±" in legend and "largest |W| of the last" in legend  # the scale is said on the page
    w_scale = float(legend.split("<span>+")[1].split(" h</span>")[0])
    assert w_scale < 0.5 * brk.W_SCALE_FLOOR  # the scale followed the run below the old floor


def test_a_disc_at_rest_stays_neutral(server) -> None:
    view = SceneView(server, s.Params(v=1.0))
    row = np.zeros(N_CH)
    for m in (0.0, 3e-16, -2e-16, 0.0):  # round-off of a disc at rest
        row[CH["M"]] = m
        view.update(row, None, None, "")
    assert _strength(view.sectors.batched_colors) < 0.05
