"""Recordings made here, read back from disk with Rerun's own reader."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr

from stickslip.app import geometry as geo
from stickslip.app.brake import build_brake
from stickslip.app.check_command import EXPECTABLE
from stickslip.app.recording import rrd
from stickslip.app.recording.layout import UNITS_NOTE, blueprint
from stickslip.app.recording.recorder import ENTITIES, SCENE_PADS, RerunLogger
from stickslip.app.recording.rrd import OLD_TIMELINE, TIMELINE
from stickslip.model.description.params import Params
from stickslip.model.description.units import Units
from stickslip.model.integration.simulate import simulate
from tests.helpers import mounted

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "RERUN_ANALYTICS": "0"}


def stickslip(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "stickslip"), *args], capture_output=True, text=True, cwd=ROOT, env=ENV, **kw
    )


def rrd_verify(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "rerun"), "rrd", "verify", str(path)], capture_output=True, text=True, env=ENV, timeout=120
    )


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory):
    """A 20-time-unit run at v = 1 recorded to disk, and its in-memory trace."""
    path = tmp_path_factory.mktemp("rec") / "v1.rrd"
    result = simulate(Params({"v": 1.0}), t_end=20.0, sample_every=50, observers=(RerunLogger(path),))
    return path, result, rrd.read(path)


def test_rrd_verify_accepts_the_file(recorded) -> None:
    path, _, _ = recorded
    r = rrd_verify(path)
    assert r.returncode == 0, r.stderr


def test_every_channel_is_finite_on_a_strictly_increasing_timeline(recorded) -> None:
    _, _, rec = recorded
    assert {e for e, _, _ in ENTITIES} <= set(rec.scalars)
    for entity, (t, v) in rec.scalars.items():
        assert np.all(np.isfinite(v)), entity
        assert np.all(np.diff(t) > 0), entity


def test_scalars_read_back_equal_the_trace(recorded) -> None:
    _, result, rec = recorded
    for entity, channel, _ in ENTITIES:
        t, v = rec.series(entity)
        assert np.array_equal(v, result[channel]), entity
        assert np.allclose(t, result["t"], atol=1e-9, rtol=0)


def _chunks(path: Path, content: str = "/**") -> list:
    from rerun.chunk import RrdReader

    return RrdReader(path).stream().filter(content=content).to_chunks()


def _ns(col) -> np.ndarray:
    return col.cast(pa.int64()).to_numpy(zero_copy_only=False)


def test_no_entity_logs_a_component_both_statically_and_per_frame(recorded) -> None:
    """Rerun shows a static component on every frame: one also logged per frame is never seen."""
    path, _, _ = recorded
    static: dict[str, set[str]] = {}
    temporal: dict[str, set[str]] = {}
    for ch in _chunks(path):
        names = {n for n in ch.to_record_batch().schema.names if ":" in n}
        (static if ch.is_static else temporal).setdefault(ch.entity_path, set()).update(names)
    both = {e: static[e] & temporal[e] for e in static.keys() & temporal.keys() if static[e] & temporal[e]}
    assert not both, both
    assert "Transform3D:translation" in temporal[f"/{SCENE_PADS[0]}"]  # what moves is logged per frame
    assert "Mesh3D:vertex_positions" in static[f"/{SCENE_PADS[0]}/lining"]  # what does not, once


def _transforms(path: Path, entity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time ns, translations (n, 3), xyzw quaternions (n, 4)) of an entity's per-frame Transform3D."""
    t, pos, quat = [], [], []
    for ch in _chunks(path, f"/{entity}"):
        if ch.is_static or ch.entity_path != f"/{entity}":
            continue
        b = ch.to_record_batch()
        t.append(_ns(b.column(TIMELINE)))
        pos += [v[0] for v in b.column("Transform3D:translation").to_pylist()]
        quat += [v[0] for v in b.column("Transform3D:quaternion").to_pylist()]
    return np.concatenate(t), np.array(pos), np.array(quat)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate points v (m, 3) by the unit quaternion q = (x, y, z, w)."""
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def test_pads_as_drawn_lie_at_the_contact_radius_at_mid_run(recorded) -> None:
    """The drawn linings' centres at mid-run sit at the ring's mean radius, on the disc's two faces."""
    path, result, _ = recorded
    scene = geo.build_scene(Params({"v": 1.0}))
    mid = Units.of(Params({"v": 1.0})).seconds(10.0) * 1e9
    for i, pad in enumerate(SCENE_PADS):
        t, pos, quat = _transforms(path, pad)
        k = int(np.argmin(np.abs(t - mid)))
        lining = next(c for c in _chunks(path, f"/{pad}/lining") if c.is_static).to_record_batch()
        verts = np.array(lining.column("Mesh3D:vertex_positions").to_pylist()[0])
        world = pos[k] + _rotate(quat[k], verts)
        centre = world.mean(axis=0)
        r = math.hypot(centre[0], centre[1])
        # radially at the ring's mean radius (x is along the tangent), on the ring's width
        assert centre[0] == pytest.approx(scene.disc.radius, abs=1e-3), (pad, centre)
        assert abs(r - scene.disc.radius) < scene.disc.width / 2, (pad, r)
        side = 1 - 2 * i  # the upper lining lies above the disc's mid-plane, the lower below
        assert np.all(side * world[:, 2] > 0), pad
        x = result["x_u" if i == 0 else "x_l"][np.argmin(np.abs(result["t"] - 10.0))]
        assert centre[1] == pytest.approx(geo.SURFACE_Y * x * scene.length, abs=2e-3)  # x at true scale


def test_the_timeline_is_physical_seconds(recorded) -> None:
    """`time` is a duration in physical seconds (t / sqrt(eta0)); no timeline holds t as seconds."""
    path, result, rec = recorded
    per_unit = Units.of(Params({"v": 1.0})).second_per_unit
    assert rec.properties["run"]["second_per_unit"] == pytest.approx(per_unit)
    batches = [c.to_record_batch() for c in _chunks(path, "/pads/upper/x") if not c.is_static]
    for b in batches:
        assert OLD_TIMELINE not in b.schema.names
        assert pa.types.is_duration(b.schema.field(TIMELINE).type)
    ns = np.concatenate([_ns(b.column(TIMELINE)) for b in batches])
    assert ns.max() == round(result["t"][-1] * per_unit * 1e9)  # 20 units = 13.85 ms, not 20 s
    t, x = rec.series("clock/t")
    assert np.array_equal(t, x)  # the dimensionless clock reads back as the series' time


def test_the_stick_series_keep_their_max_at_every_zoom(recorded) -> None:
    """Zoomed out, a 0/1 series aggregated by its mean reads 0..0.5: the stick series keep the max."""
    path, _, _ = recorded
    for pad in ("upper", "lower"):
        b = next(c for c in _chunks(path, f"/pads/{pad}/stick") if c.is_static).to_record_batch()
        policy = b.column("SeriesLines:aggregation_policy").to_pylist()[0][0]
        assert policy == rr.components.AggregationPolicy.Max.value, policy


def test_an_older_recording_is_refused_in_one_line(tmp_path: Path) -> None:
    """A file with the old timeline 't' (dimensionless time as seconds) is refused, with the reason."""
    old = tmp_path / "old.rrd"
    stream = rr.RecordingStream("stickslip")
    stream.save(old)
    stream.send_columns(
        "pads/upper/x",
        indexes=[rr.TimeColumn("t", duration=[0.0, 1.0])],
        columns=rr.Scalars.columns(scalars=[0.0, 1.0]),
    )
    stream.flush()
    del stream
    with pytest.raises(rrd.RecordingError, match="older stickslip"):
        rrd.read(old)


def test_blueprint_and_properties_are_in_the_file(recorded) -> None:
    _, _, rec = recorded
    assert rec.n_blueprints >= 1
    assert rec.properties["params"]["v"] == 1.0
    assert rec.properties["params"]["friction"] == "stick"
    assert rec.properties["run"]["code_version"].startswith("0.")
    assert rec.complete


def test_spectra_have_a_frequency_axis(recorded) -> None:
    """Each pad's x and y spectrum: a bar chart with frequencies as abscissa, every 10 time units."""
    path, _, _ = recorded
    from rerun.chunk import RrdReader

    chunks = RrdReader(path).stream().to_chunks()
    for entity in ("/spectra/upper/x", "/spectra/upper/y", "/spectra/lower/x", "/spectra/lower/y"):
        batches = [c.to_record_batch() for c in chunks if c.entity_path == entity]
        assert sum(b.num_rows for b in batches) == 2, entity  # at t = 10 and t = 20
        assert all({"BarChart:values", "BarChart:abscissa"} <= set(b.schema.names) for b in batches)


@pytest.mark.parametrize(("v", "regime"), [(1.0, "stick-slip"), (2.0, "decaying")])
def test_cli_run_then_check(tmp_path: Path, v: float, regime: str) -> None:
    out = tmp_path / f"v{v:g}.rrd"
    r = stickslip("run", "--v", str(v), "--t-end", "40", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "regime" in r.stdout and regime in r.stdout
    c = stickslip("check", str(out), "--expect", regime, "--json")
    assert c.returncode == 0, c.stderr
    info = json.loads(c.stdout)
    assert info["regime"] == regime and info["complete"] is True
    for key in ("stick_fraction", "dominant_hz", "amplitude", "x1_min", "x1_max", "t_start", "t_end"):
        assert key in info
    for other in EXPECTABLE:
        if other != regime:
            assert stickslip("check", str(out), "--expect", other).returncode == 1


def test_check_refuses_an_unreadable_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording at all")
    r = stickslip("check", str(bad))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert stickslip("check", str(tmp_path / "missing.rrd")).returncode == 2


def test_recordings_are_deterministic(tmp_path: Path) -> None:
    a, b = tmp_path / "a.rrd", tmp_path / "b.rrd"
    for out in (a, b):
        assert stickslip("run", "--v", "1", "--t-end", "10", "--out", str(out)).returncode == 0
    ra, rb = rrd.read(a), rrd.read(b)
    assert set(ra.scalars) == set(rb.scalars)
    for entity in ra.scalars:
        assert np.array_equal(ra.scalars[entity][1], rb.scalars[entity][1]), entity


def _start_long_run(out: Path) -> subprocess.Popen:
    proc = subprocess.Popen(
        [str(BIN / "stickslip"), "run", "--v", "1", "--t-end", "100000", "--out", str(out)],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while time.time() < deadline and (not out.exists() or out.stat().st_size < 2_000_000):
        time.sleep(0.2)
    assert out.exists() and out.stat().st_size >= 2_000_000, "the run did not start writing"
    return proc


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_leaves_a_valid_recording(tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "interrupted.rrd"
    proc = _start_long_run(out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err  # 130 for SIGINT, 143 for SIGTERM
    assert "Traceback" not in err
    assert rrd_verify(out).returncode == 0
    c = stickslip("check", str(out), "--json")
    assert c.returncode == 0, c.stderr
    info = json.loads(c.stdout)
    assert info["complete"] is True and info["t_end"] > 1.0


def test_killed_run_is_read_as_far_as_it_goes(tmp_path: Path) -> None:
    out = tmp_path / "killed.rrd"
    proc = _start_long_run(out)
    proc.kill()
    proc.communicate(timeout=60)
    c = stickslip("check", str(out), "--json")
    assert c.returncode == 0, c.stderr
    info = json.loads(c.stdout)
    assert info["complete"] is False
    assert "cut off" in info["note"]
    assert info["t_end"] > 1.0 and info["regime"] == "stick-slip"


def test_fd_model_records_the_whole_deflection(tmp_path: Path) -> None:
    out = tmp_path / "fd.rrd"
    r = stickslip("run", "--model", "fd", "--v", "1", "--t-end", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    from rerun.chunk import RrdReader

    rows = [c.to_record_batch() for c in RrdReader(out).stream().to_chunks() if c.entity_path == "/disc/W"]
    strips = [s for b in rows for s in b.column("LineStrips2D:strips").to_pylist()]
    assert len(strips) >= 30  # 10 frames per time unit
    assert {len(s[0]) for s in strips} == {50}  # p = 50 nodes, (x, W) each
    assert rrd.read(out).properties["params"]["model"] == "fd"


# --- coalescing (issue 10) ------------------------------------------------------------
def test_tiny_chunks_are_written_like_a_run(tmp_path: Path) -> None:
    """The live loop hands the logger 2 rows at a time: the file must match `run`'s, not grow 30x."""
    p = Params({"v": 1.0})
    big, tiny = tmp_path / "big.rrd", tmp_path / "tiny.rrd"
    simulate(p, t_end=20.0, sample_every=50, observers=(RerunLogger(big),))
    simulate(p, t_end=20.0, sample_every=50, chunk_steps=100, observers=(RerunLogger(tiny),))
    rb, rt = rrd.read(big), rrd.read(tiny)
    for entity, _, _ in ENTITIES:
        assert np.array_equal(rb.series(entity)[1], rt.series(entity)[1]), entity
    n_big, n_tiny = rrd.scan(big).messages, rrd.scan(tiny).messages
    assert n_tiny <= 3 * n_big, (n_big, n_tiny)  # one message per call would be ~2000 x 33
    assert tiny.stat().st_size < 1.5 * big.stat().st_size
    assert rrd_verify(tiny).returncode == 0


def test_rows_of_a_paused_session_reach_the_disk(tmp_path: Path) -> None:
    """Rows wait at most flush_s of wall time, even when no further chunk comes (a paused live view)."""
    from stickslip.model.integration.simulate import Simulator
    from stickslip.model.systems.build import build

    out = tmp_path / "paused.rrd"
    sim = Simulator(build(Params({"v": 1.0})), sample_every=50)
    logger = RerunLogger(out, flush_s=0.3)
    logger.start(sim)
    logger.chunk(sim.advance(1000))  # 20 rows, far fewer than a batch
    time.sleep(1.5)
    t, _ = rrd.read(out).series("pads/upper/x")  # read while the file is still open
    assert t[-1] == pytest.approx(0.1)
    logger.close("ok", "test", sim.t)
    assert rrd.read(out).complete


# --- output paths (issue 11.2, 11.3) -----------------------------------------------------
def _refused(capsys: pytest.CaptureFixture, argv: list[str], fragment: str) -> None:
    from stickslip.app import cli

    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert fragment in err[0] and str(argv[-1]) in err[0], err[0]


def test_bad_output_paths_are_one_line_before_the_run(tmp_path: Path, capsys) -> None:
    as_dir = tmp_path / "dir.rrd"
    as_dir.mkdir()
    a_file = tmp_path / "file"
    a_file.write_text("x")
    run = ["run", "--t-end", "1", "--out"]
    _refused(capsys, [*run, str(tmp_path)], "is a directory")
    _refused(capsys, [*run, str(as_dir)], "is a directory")
    _refused(capsys, [*run, str(tmp_path / "run.txt")], "must end in .rrd")
    _refused(capsys, [*run, str(a_file / "x.rrd")], "is not a directory")
    _refused(capsys, [*run, "/proc/no/such/x.rrd"], "cannot be created")
    _refused(capsys, ["reproduce", "--quick", "--out", str(a_file)], "is a file, not a folder")
    assert not (tmp_path / "run.txt").exists()


def test_permission_denied_is_one_line(tmp_path: Path, capsys) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    if subprocess.run(["chattr", "+i", str(locked)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not permitted here")
    try:  # immutable: even root is refused (EPERM)
        _refused(capsys, ["run", "--t-end", "1", "--out", str(locked / "x.rrd")], "permission denied")
        _refused(capsys, ["reproduce", "--quick", "--out", str(locked / "sub")], "permission denied")
    finally:
        subprocess.run(["chattr", "-i", str(locked)], check=True)


def test_read_only_file_system_is_one_line(tmp_path: Path, capsys) -> None:
    src = tmp_path / "src"
    src.mkdir()
    with mounted(tmp_path / "ro", "--bind", "-o", "ro", str(src)) as ro:
        _refused(capsys, ["run", "--t-end", "1", "--out", str(ro / "x.rrd")], "read-only file system")


def test_a_full_disk_stops_the_run_and_leaves_a_readable_file(tmp_path: Path) -> None:
    """Issue 11.3: a 48 MB tmpfs fills mid-run: one line, exit 2, and check reads the part written."""
    with mounted(tmp_path / "small", "-t", "tmpfs", "-o", "size=48M", "tmpfs") as small:
        out = small / "full.rrd"
        r = stickslip("run", "--v", "1", "--t-end", "5000", "--out", str(out))
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "no space left" in lines[0] and str(out) in lines[0], r.stderr
        c = stickslip("check", str(out), "--json")
        assert c.returncode == 0, c.stderr
        info = json.loads(c.stdout)
        assert info["status"] == "cut-off" and info["complete"] is False
        assert 20.0 < info["t_stop"] < 5000.0 and info["samples"] > 1000
        assert stickslip("check", str(out), "--expect", "stick-slip").returncode == 1


def test_live_session_records_like_a_run(tmp_path: Path) -> None:
    """Issue 10: the real live loop (tiny chunks every ~10 ms) writes ~0.2 MB per time unit, not ~5-7."""
    from stickslip.app.live.session import LiveSim

    out = tmp_path / "live.rrd"
    sim = LiveSim(Params({"v": 1.0}), rate=40.0, record=out)
    sim.start()
    deadline = time.time() + 90
    while time.time() < deadline and sim.snapshot().t < 60.0 and not sim.failed:
        time.sleep(0.2)
    sim.stop()
    assert not sim.failed, sim.error
    rec = rrd.read(out)
    assert rec.complete
    t, _ = rec.series("pads/upper/x")
    assert t[-1] >= 40.0
    assert np.all(np.diff(t) > 0)
    static = 0.3e6  # blueprint, mesh topology, properties
    mb_per_unit = (out.stat().st_size - static) / 1e6 / t[-1]
    assert mb_per_unit < 0.3, mb_per_unit
    assert rrd.scan(out).messages < 40 * 34, rrd.scan(out).messages  # ~34 per batch of 2 s or 82 units


FILL_UP = """
import sys
import stickslip.app.recording.writer as writer
from stickslip.app.recording.recorder import RecordingWriteError, RerunLogger
from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import simulate

writer.RESERVE_BYTES = -(10**15)  # no space check: Rerun's own file writer meets the full disk
logger = RerunLogger(sys.argv[1])
try:
    simulate(Params({"v": 1.0}), t_end=2000.0, keep_trace=False, observers=(logger,))
except RecordingWriteError as exc:
    logger.close_quietly()
    print(exc)
    sys.exit(2)
"""


def test_a_failing_file_writer_stops_the_run_in_one_line(tmp_path: Path) -> None:
    """When Rerun's writer itself hits the full disk: one line, no hang, and the file reads as cut off."""
    with mounted(tmp_path / "tiny", "-t", "tmpfs", "-o", "size=3M", "tmpfs") as tiny:
        out = tiny / "full.rrd"
        cmd = [sys.executable, "-c", FILL_UP, str(out)]
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=ENV, timeout=180)
        assert r.returncode == 2, r.stderr
        assert "no space left" in r.stdout and str(out) in r.stdout
        assert r.stderr.strip() == "", r.stderr  # Rerun's own multi-line error log is silenced
        info = json.loads(stickslip("check", str(out), "--json").stdout)
        assert info["status"] == "cut-off" and info["complete"] is False and info["samples"] > 100


def test_a_recording_without_footer_reads_and_checks_as_complete(tmp_path: Path, capsys) -> None:
    """footer=False (long live sessions: flat memory) still gives a complete, checkable file."""
    from stickslip.app import cli

    out = tmp_path / "nofooter.rrd"
    simulate(Params({"v": 1.0}), t_end=20.0, observers=(RerunLogger(out, footer=False),))
    assert not rrd.scan(out).ended  # no end-of-stream marker, no manifest
    assert rrd.read(out).complete
    assert cli.main(["check", str(out), "--expect", "stick-slip"]) == 0
    capsys.readouterr()


def test_the_physical_forces_are_in_kn(recorded) -> None:
    """The physical tab's forces: P = P̄ h and F = F̄ h in kN (Eq. 3), sample for sample, and of the
    size Table 1 gives by hand: at the preload the series springs K_y, K_en carry 3.50 MN, so the
    pressure oscillates about ±3502 kN (the upper pad's negative)."""
    _, result, rec = recorded
    h = Params({"v": 1.0}).h
    for pad in ("upper", "lower"):
        for quantity in ("pressure", "friction"):
            t, kn = rec.series(f"physical/contact/{pad}/{quantity}")
            _, bar = rec.series(f"contact/{pad}/{quantity}")
            assert len(t) == len(result["t"]) and np.allclose(kn, bar * h * 1e-3, rtol=1e-12, atol=0.0)
    _, p_upper = rec.series("physical/contact/upper/pressure")
    _, p_lower = rec.series("physical/contact/lower/pressure")
    assert np.median(p_upper) == pytest.approx(-3501.6, rel=0.1) and np.median(p_lower) == pytest.approx(
        3501.6, rel=0.1
    )


def test_the_physical_tab_says_what_the_si_values_mean(recorded) -> None:
    """Issue 24 item 3: the Rerun view says, as the page and `run` do, where the paper's scales put
    the model (v = 1 slides at ~1444 m/s, a car disc at 5-40 m/s), in a text view of the physical tab."""
    path, _, _ = recorded
    text = next(c for c in _chunks(path, f"/{UNITS_NOTE}") if c.is_static).to_record_batch()
    note = " ".join(str(v) for col in text.columns for v in col.to_pylist() if "1444" in str(v))
    assert "1444 m/s" in note and "5-40 m/s" in note and "not a car brake" in note, note
    p = Params({"v": 1.0})
    physical = blueprint(build_brake(p).scene, Units.of(p)).root_container.contents[1]

    def views(box):
        for c in getattr(box, "contents", None) or []:
            yield c
            yield from views(c)

    texts = [v.origin for v in views(physical) if type(v).__name__ == "TextDocumentView"]
    assert texts == [f"/{UNITS_NOTE}"], texts
