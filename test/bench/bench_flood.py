"""Input-flood benchmark: chain_drive_node at 1 kHz while four processes
publish to its inputs as fast as they can.

The node is driven normally first (engine/speed 300 rad/s and
engine/torque 100 N·m at 50 Hz from a probe in this process, which goes on
through the flood), then four ``python -m test.flood`` processes (speed,
nan, joint, huge_joint: a 200 000-joint JointState of about 5.6 MB) are
started together.  On two cores the busy floods delay each other's start
by up to a few seconds, so each sends for SEND_S seconds and the figures
are taken over the time all four run: each exits right after its sending,
so that window is [last exit - SEND_S, first exit], about FLOOD_S.

The figures come from the node's own /diagnostics (1 Hz on its steady
clock): ticks per second from the ``ticks`` counter over the
diagnostics stamps (the node's clock), the longest interval between two
consecutive diagnostics stamps over the window, the input rates the node
reports taking and its rejections per second; from /proc its VmRSS (MiB)
before the flood, at the end of the window and at its peak, and its CPU
(user + system) over the window.  The counts the flood processes print are
for their whole SEND_S.  The diagnostics and the /proc samples go to
out/bench_flood_timeline.log.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64

from ..ros_graph import Probe, Process, executable, ros_domain, ros_env, wait_for

ROOT = Path(__file__).resolve().parents[2]
STATUS = "chain_drive: model"
KINDS = ("speed", "nan", "joint", "huge_joint")
FLOOD_S = 8.0  # all four at once
SEND_S = FLOOD_S + 4.0  # each, to cover their staggered starts
BASELINE_REPORTS = 2  # diagnostics intervals (about 1 s each) of normal driving
DRIVE_PERIOD_S = 0.02  # 50 Hz


@dataclass(frozen=True)
class Report:
    received_s: float  # time.monotonic() in this process
    stamp_s: float  # the node's clock when it published
    values: dict[str, str]

    @property
    def ticks(self) -> int:
        return int(self.values["ticks"])

    @property
    def rejected(self) -> int:
        return int(self.values["rejected_total"])

    def rate(self, topic: str) -> float:
        return float(self.values[f"input_rate_hz {topic}"])


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS for process {pid}")


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _per_s(first: Report, last: Report, count: int) -> float:
    return count / (last.stamp_s - first.stamp_s)


def _write_timeline(
    path: Path,
    reports: list[Report],
    samples: list[tuple[float, float, float]],
    launch_s: float,
    exits: dict[int, float],
    start_s: float,
    end_s: float,
) -> None:
    """The diagnostics as received and the node's memory and CPU, times from
    the floods' launch."""
    lines = [
        "exits " + ", ".join(f"{KINDS[i]} {t - launch_s:.2f}" for i, t in sorted(exits.items())),
        f"window {start_s - launch_s:.2f} to {end_s - launch_s:.2f}",
        "received_s stamp_s ticks rejected_total "
        + " ".join(k for k in reports[-1].values if k.startswith("input_rate")),
    ]
    for r in reports:
        rates = " ".join(v for k, v in r.values.items() if k.startswith("input_rate"))
        lines.append(f"{r.received_s - launch_s:.2f} {r.stamp_s:.3f} {r.ticks} {r.rejected} {rates}")
    lines.append("time_s VmRSS_MiB cpu_s")
    lines.extend(f"{t - launch_s:.2f} {mb:.1f} {cpu:.2f}" for t, mb, cpu in samples)
    path.write_text("\n".join(lines) + "\n")


def run(out_dir: Path) -> dict[str, float]:
    reports: list[Report] = []
    lock = threading.Lock()

    def on_diagnostics(msg: DiagnosticArray) -> None:
        now = time.monotonic()
        for status in msg.status:
            if status.name == STATUS:
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                with lock:
                    reports.append(Report(now, stamp, {kv.key: kv.value for kv in status.values}))

    def snapshot() -> list[Report]:
        with lock:
            return list(reports)

    with ros_domain() as domain:
        node = Process([executable("chain_drive", "chain_drive_node")], domain, out_dir / "bench_flood_node.log")
        probe = Probe(domain)
        floods: list[subprocess.Popen[str]] = []
        stop = threading.Event()
        pub_speed = probe.publisher(Float64, "engine/speed")
        pub_torque = probe.publisher(Float64, "engine/torque")

        def drive() -> None:
            next_t = time.perf_counter()
            while not stop.is_set():
                pub_speed.publish(Float64(data=300.0))
                pub_torque.publish(Float64(data=100.0))
                next_t += DRIVE_PERIOD_S
                time.sleep(max(0.0, next_t - time.perf_counter()))

        driver = threading.Thread(target=drive, daemon=True)
        flood_log = open(out_dir / "bench_flood_floods.log", "w")  # noqa: SIM115 - closed below
        try:
            probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
            wait_for(lambda: pub_speed.get_subscription_count() and pub_torque.get_subscription_count(), 20, "node")
            driver.start()
            first = wait_for(lambda: next((r for r in snapshot() if r.ticks > 0), None), 20, "the first ticks")
            wait_for(
                lambda: sum(r.received_s > first.received_s for r in snapshot()) >= BASELINE_REPORTS, 10, "diagnostics"
            )
            baseline = [r for r in snapshot() if r.received_s >= first.received_s]

            pid = node.popen.pid
            rss_before = _rss_mb(pid)
            launch_s = time.monotonic()
            floods = [
                subprocess.Popen(
                    [sys.executable, "-m", "test.flood", kind, str(SEND_S)],
                    cwd=ROOT,
                    env=ros_env(domain),
                    stdout=subprocess.PIPE,
                    stderr=flood_log,
                    text=True,
                )
                for kind in KINDS
            ]
            exits: dict[int, float] = {}
            samples: list[tuple[float, float, float]] = []  # (time, VmRSS MiB, CPU s) of the node
            deadline = time.monotonic() + SEND_S + 30.0
            while len(exits) < len(floods):
                if time.monotonic() > deadline:
                    raise RuntimeError("the flood processes did not end")
                if not node.alive():
                    raise RuntimeError(f"chain_drive_node died in the flood: {node.output()[-2000:]}")
                now = time.monotonic()
                samples.append((now, _rss_mb(pid), _cpu_s(pid)))
                for i, p in enumerate(floods):
                    if i not in exits and p.poll() is not None:
                        exits[i] = now
                time.sleep(0.05)
            sent = []
            for kind, p in zip(KINDS, floods, strict=True):
                out, _ = p.communicate()
                if p.returncode != 0 or not out.strip():
                    raise RuntimeError(f"flood {kind} failed (exit {p.returncode}): see bench_flood_floods.log")
                sent.append(float(out.split()[-1]))
            # One more report, to see a stall that runs to the end of the flood.
            end_s = min(exits.values())
            wait_for(lambda: snapshot()[-1].received_s > end_s + 1.0, 10, "diagnostics after the flood")
            if not node.alive():
                raise RuntimeError(f"chain_drive_node died after the flood: {node.output()[-2000:]}")
        finally:
            stop.set()
            if driver.is_alive():
                driver.join()
            for p in floods:
                if p.poll() is None:
                    p.kill()
                    p.wait()
            flood_log.close()
            node.stop()
            probe.close()

    start_s = max(exits.values()) - SEND_S
    every = snapshot()
    _write_timeline(out_dir / "bench_flood_timeline.log", every, samples, launch_s, exits, start_s, end_s)
    inside = [x for x in samples if start_s <= x[0] <= end_s]
    until_end = [x for x in samples if x[0] <= end_s]
    during = [r for r in every if start_s <= r.received_s <= end_s]
    if len(during) < 2:
        raise RuntimeError(f"only {len(during)} diagnostics during the flood")
    # Every interval that overlaps the window, so that a stall shows however it falls.
    gaps = [
        b.stamp_s - a.stamp_s for a, b in itertools.pairwise(every) if a.received_s < end_s and b.received_s > start_s
    ]
    rates = during[1:]  # each rate covers the interval since the report before it
    a, b = during[0], during[-1]
    return {
        "flood_base_ticks_per_s": _per_s(baseline[0], baseline[-1], baseline[-1].ticks - baseline[0].ticks),
        "flood_ticks_per_s": _per_s(a, b, b.ticks - a.ticks),
        "flood_diag_gap_max_s": max(gaps),
        "flood_rss_before_MB": rss_before,
        "flood_rss_end_MB": until_end[-1][1],
        "flood_rss_peak_MB": max(x[1] for x in until_end),
        "flood_node_cpu_percent": 100.0 * (inside[-1][2] - inside[0][2]) / (inside[-1][0] - inside[0][0]),
        **{f"flood_sent_{kind}": n for kind, n in zip(KINDS, sent, strict=True)},
        "flood_in_speed_hz": sum(r.rate("engine/speed") for r in rates) / len(rates),
        "flood_in_torque_hz": sum(r.rate("engine/torque") for r in rates) / len(rates),
        "flood_in_joint_hz": sum(r.rate("engine/joint_state") for r in rates) / len(rates),
        "flood_rejected_per_s": _per_s(a, b, b.rejected - a.rejected),
        "flood_window_s": end_s - start_s,
    }


def main() -> int:
    from .bench_all import TARGETS

    out = ROOT / "out"
    out.mkdir(exist_ok=True)
    for key, value in run(out).items():
        unit = TARGETS.get(key, ("", 0.0, ""))[2]
        print(f"{key:<24} {value:14.4g} {unit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
