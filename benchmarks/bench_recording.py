"""Benchmark: what recording costs: run time, file size per time unit and per wall second, memory.

Run:  .venv/bin/python benchmarks/bench_recording.py [--t-end 100] [--repeats 3]
      .venv/bin/python benchmarks/bench_recording.py --live [--seconds 30] [--rates 1,30,100,1000]
      .venv/bin/python benchmarks/bench_recording.py --replay FILE.rrd   (or --big GB: write one)
      .venv/bin/python benchmarks/bench_recording.py --profile [--t-end 100]

Default: the same run (v = 1, stick-slip, default sample rates) is timed without any observer
and with the Rerun logger, alternately, best of N each; the ratio is the cost of recording.

``--live``: `stickslip live --duration S` at each rate, plain and with ``--record``, in
separate processes: the recording's MB per simulated time unit and per wall second (its size
over the seconds the simulation ran, compile excluded), and the peak RSS (VmHWM) of each.
``--profile``: where a recorded run's time goes (cProfile, the writer on the simulation's thread):
the kernel, the spectra, the brake's frames, the scalars, the file's start and close.
``--replay``: `stickslip replay FILE` (its peak RSS, the seconds to its URL and until the whole
file is read, from its page header) and `stickslip check FILE` (peak RSS, wall time).
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
EXE = Path(sys.executable).parent / "stickslip"


def watch(cmd: list[str], until: str | None = None, done: str | None = None) -> dict[str, object]:
    """Run ``cmd``; its output, peak RSS (MB), wall seconds, when a line matching ``until`` first
    appeared (seconds), and when one matching ``done`` did (then the command is stopped)."""
    t0 = time.perf_counter()
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    peak = [0.0]

    def sample() -> None:
        while proc.poll() is None:
            try:
                with open(f"/proc/{proc.pid}/status") as f:
                    for line in f:
                        if line.startswith("VmHWM"):
                            peak[0] = max(peak[0], int(line.split()[1]) / 1024)
            except OSError:
                pass
            time.sleep(0.05)

    threading.Thread(target=sample, daemon=True).start()
    lines, seen, finished = [], None, None
    assert proc.stdout is not None
    for line in proc.stdout:
        lines.append(line)
        if until and seen is None and re.search(until, line):
            seen = time.perf_counter() - t0
        if done and finished is None and re.search(done, line):
            finished = time.perf_counter() - t0
            time.sleep(0.3)  # the last RSS sample
            proc.send_signal(signal.SIGINT)
    proc.wait()
    wall = time.perf_counter() - t0
    return {"out": "".join(lines), "rss": peak[0], "wall": wall, "seen": seen, "done": finished}


def live(rate: float, seconds: float, record: Path | None) -> dict[str, object]:
    cmd = [str(EXE), "live", "--port", "0", "--rate", f"{rate:g}", "--duration", f"{seconds:g}"]
    if record is not None:
        cmd += ["--record", str(record)]
    r = watch(cmd)
    m = re.search(r"t = ([0-9.]+), frames = \d+ in [0-9.]+ s, compile = ([0-9.]+) s", str(r["out"]))
    if not m:
        raise SystemExit(f"stickslip live said:\n{r['out']}")
    r["t"], r["compile"] = float(m.group(1)), float(m.group(2))
    return r


def bench_live(rates: list[float], seconds: float) -> None:
    live(1.0, 3.0, None)  # the kernels compiled (or loaded) before anything is timed
    print(f"stickslip live --duration {seconds:g} (compile excluded), plain and --record:")
    print("  rate | plain RSS | recorded RSS | t reached |   size | MB/time unit | MB/wall s | thinning")
    with tempfile.TemporaryDirectory() as tmp:
        for rate in rates:
            plain = live(rate, seconds, None)
            out = Path(tmp) / f"live-{rate:g}.rrd"
            rec = live(rate, seconds, out)
            size = out.stat().st_size / 1e6
            ran = seconds - float(rec["compile"])  # type: ignore[arg-type]
            thin = re.search(r"thinned .*?\)", str(rec["out"]))
            print(
                f"  {rate:4g} | {plain['rss']:6.0f} MB | {rec['rss']:9.0f} MB | {rec['t']:9.1f} | "
                f"{size:6.1f} | {size / max(float(rec['t']), 1e-9):12.3f} | {size / ran:9.2f} | "  # type: ignore[arg-type]
                f"{thin.group(0) if thin else 'none'}"
            )
            summary = [ln for ln in str(rec["out"]).splitlines() if "recording saved" in ln]
            print(f"         {summary[-1] if summary else 'no summary line'}")


def bench_replay(path: Path) -> None:
    size = path.stat().st_size / 1e9
    cmd = [str(EXE), "replay", str(path), "--port", "0", "--duration", "300"]
    r = watch(cmd, until=r"stickslip replay: .* at http", done=r"read (all|part) of")
    if r["seen"] is None:
        raise SystemExit(f"stickslip replay said:\n{r['out']}")
    print(f"replay {path} ({size:.2f} GB): URL after {r['seen']:.1f} s, read after {r['done'] or 0:.1f} s")
    print(f"  peak RSS {r['rss']:.0f} MB")
    c = watch([str(EXE), "check", str(path)])
    print(f"check  {path}: {c['wall']:.1f} s, peak RSS {c['rss']:.0f} MB")
    from stickslip.app.live.replay import Player

    t0 = time.perf_counter()
    player = Player.load(path)
    took = time.perf_counter() - t0
    print(f"  Player.load (in this process): all {player.store.n:,} rows read in {took:.1f} s")
    t0 = time.perf_counter()
    for k in range(200):
        player.seek(player.t_range[1] * k / 200)
        player.snapshot()
    print(f"  200 seeks + snapshots: {1e3 * (time.perf_counter() - t0) / 200:.2f} ms each")


def write_big(gb: float, out: Path) -> None:
    """A recording of about ``gb`` GB: `stickslip run` at v = 1 (~0.22 MB per time unit)."""
    t_end = gb * 1e3 / 0.22
    subprocess.run([str(EXE), "run", "--t-end", f"{t_end:.0f}", "--out", str(out)], check=True)


def bench_run(t_end: float, repeats: int, sample_every: int, frame_rate: float) -> None:
    from stickslip.app.recording.recorder import RerunLogger
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import simulate

    p = Params({"v": 1.0})
    simulate(p, t_end=1.0, keep_trace=False)  # compile / load the kernels
    bare, recorded, size = [], [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            t0 = time.perf_counter()
            simulate(p, t_end=t_end, sample_every=sample_every, keep_trace=False)
            bare.append(time.perf_counter() - t0)
            out = Path(tmp) / f"r{i}.rrd"
            t0 = time.perf_counter()
            logger = RerunLogger(out, frame_rate=frame_rate)
            simulate(p, t_end=t_end, sample_every=sample_every, keep_trace=False, observers=(logger,))
            recorded.append(time.perf_counter() - t0)
            size = out.stat().st_size
    b, r = min(bare), min(recorded)
    print(
        f"run of {t_end:g} time units at v = 1 (sample every {sample_every} steps, "
        f"{frame_rate:g} frames per time unit), best of {repeats}:"
    )
    print(f"  without logging  {b:.3f} s")
    print(f"  recorded         {r:.3f} s   = {r / b:.2f} x")
    print(f"  .rrd size        {size / 1e6:.1f} MB = {size / 1e6 / t_end:.2f} MB per time unit")


def profile_run(t_end: float) -> None:
    import cProfile
    import pstats

    from stickslip.app.recording.recorder import RerunLogger
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import simulate

    p = Params({"v": 1.0})
    simulate(p, t_end=1.0, keep_trace=False)  # compile / load the kernels
    with tempfile.TemporaryDirectory() as tmp:
        logger = RerunLogger(Path(tmp) / "p.rrd", threaded=False)
        prof = cProfile.Profile()
        prof.runcall(simulate, p, t_end=t_end, keep_trace=False, observers=(logger,))
    raw: dict = pstats.Stats(prof).stats  # type: ignore[attr-defined]  # (file, line, name) -> counts, times
    parts = {
        "RK4 kernel": "rk4.py:.*(chunk)",
        "spectra": "recorder.py:.*(_spectra)",
        "brake frames": "recorder.py:.*(_frames)",
        "one batch, all": "recorder.py:.*(_write)",
        "start (static)": "recorder.py:.*(start)",
        "close (last flush)": "writer.py:.*(close)",
    }
    print(f"recorded run of {t_end:g} time units at v = 1, writer on the simulation's thread (cProfile):")
    for name, pattern in parts.items():
        total = sum(v[3] for k, v in raw.items() if re.search(pattern, f"{k[0]}:{k[1]}({k[2]})"))
        print(f"  {name:20s} {total:6.3f} s")


def main() -> None:
    from stickslip.app.recording.recorder import FRAME_RATE

    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sample-every", type=int, default=50)
    ap.add_argument("--frame-rate", type=float, default=FRAME_RATE)
    ap.add_argument("--live", action="store_true", help="live --record at several rates")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rates", default="1,30,100,1000")
    ap.add_argument("--replay", type=Path, metavar="FILE.rrd", help="replay's and check's memory on FILE")
    ap.add_argument("--big", type=float, metavar="GB", help="write a recording of about GB first (--replay)")
    ap.add_argument("--profile", action="store_true", help="where a recorded run's time goes")
    args = ap.parse_args()
    if args.profile:
        profile_run(args.t_end)
    elif args.live:
        bench_live([float(r) for r in args.rates.split(",")], args.seconds)
    elif args.replay is not None:
        if args.big:
            write_big(args.big, args.replay)
        bench_replay(args.replay)
    else:
        bench_run(args.t_end, args.repeats, args.sample_every, args.frame_rate)


if __name__ == "__main__":
    main()
