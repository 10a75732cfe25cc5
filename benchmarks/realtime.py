"""Benchmark of the two-process loop: 10 s at 1 kHz, controller and plant over loopback UDP.

Run: ``python benchmarks/realtime.py [--seconds 10] [--plant own|mujoco] [--winch-mode length|torque]
[--no-realtime]``.

Starts ``cdpr serve-plant`` and ``cdpr control`` as two processes (SCHED_FIFO and CPU
pinning when allowed, unless ``--no-realtime``) on the paper's planar robot with LBSC,
length winches (``--winch-mode torque``: the robot with its winch drivetrains,
paper_planar_winches, in torque mode, the commands carrying the motor torques: protocol
version 4) and the paper's disturbance, on a 5 cm circle so that the run can last
10 s, and prints what the controller recorded: period error, compute time, round trip
(median, p99, max) and deadline misses, with the plant's counters, the load average
before the run and what each process said about its scheduling. Goals (the issue's):
p99 period error under 100 us, fewer than 0.1 % deadline misses, median round trip under
150 us on loopback — printed as measured, met or not.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASE = """name: realtime_bench
title: Real-time benchmark (paper's robot, LBSC, disturbance, circle)
robot: %(robot)s
trajectory: {type: circle, center: [0.5, 0.5, 0.0], radius: 0.05, period: 5.0, axes: [0, 1]}
duration: %(seconds)s
control_period: 0.001
plant: {type: %(plant)s, step: 0.0001, winch_mode: %(winch_mode)s}
controller:
  kp: [100.0, 100.0, 100.0]
  kd: [20.0, 20.0, 20.0]
  tension_method: lbsc
  tension_options: {sigma_min: 50.0}
disturbance: {type: sinusoid, amplitude: [0.0, 5.0, 0.0], frequency: 2.0, start: 0.5, end: 1.5}
"""


def cdpr(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cdpr", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--plant", choices=["own", "mujoco"], default="own")
    ap.add_argument("--winch-mode", choices=["length", "torque"], default="length",
                    help="torque: paper_planar_winches, motor torques in the commands")
    ap.add_argument("--no-realtime", action="store_true", help="normal scheduling for both processes")
    ap.add_argument("--spin-us", type=float, default=150.0)
    args = ap.parse_args()
    rt = ["--no-realtime"] if args.no_realtime else []
    spin = ["--spin-us", str(args.spin_us)]
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "realtime_bench.yaml"
        robot = "paper_planar_winches" if args.winch_mode == "torque" else "paper_planar"
        case.write_text(CASE % {"seconds": args.seconds, "plant": args.plant, "robot": robot,
                                "winch_mode": args.winch_mode})
        load = os.getloadavg()
        plant = cdpr("serve-plant", str(case), "--port", "0", "--wait", "300", "--out", tmp, *rt, *spin)
        assert plant.stdout is not None
        plant_lines = []
        port = None
        for line in plant.stdout:
            plant_lines.append(line)
            m = re.search(r"listening on udp://127\.0\.0\.1:(\d+)", line)
            if m:
                port = m.group(1)
                break
        if port is None:
            sys.exit("the plant server did not start:\n" + "".join(plant_lines))
        t0 = time.monotonic()
        ctl = subprocess.run([sys.executable, "-m", "cdpr", "control", str(case), "--plant", f"udp://127.0.0.1:{port}",
                              "--out", tmp, "--connect-timeout", "300", *rt, *spin],
                             capture_output=True, text=True, timeout=args.seconds + 600)
        wall = time.monotonic() - t0
        rest, _ = plant.communicate(timeout=60)
        plant_lines.extend(rest.splitlines())
        if ctl.returncode != 0:
            sys.exit(f"the controller stopped (status {ctl.returncode}):\n{ctl.stdout}{ctl.stderr}")
        meta = json.loads((Path(tmp) / "realtime_bench.json").read_text())["metadata"]["realtime"]
    t = meta["timing"]
    pe, cp, rtt = t["period_error_us"], t["compute_us"], t["rtt_us"]
    print(f"two processes on loopback, {args.seconds:g} s at 1 kHz, {args.plant} plant, LBSC, {args.winch_mode} "
          f"winches; "
          f"{os.cpu_count()} CPUs, load average before the run {load[0]:.2f} (1 min), "
          f"controller process {wall:.1f} s wall")
    print("scheduling: controller: " + "; ".join(meta["scheduling"]))
    said = [ln.split("serve-plant: ", 1)[1].strip() for ln in plant_lines if "serve-plant: " in ln
            and any(w in ln for w in ("SCHED_FIFO", "pinned", "scheduling off", "CPU pinning"))]
    print("            plant: " + "; ".join(said))
    for label, s, goal, key in (("period error |dT - T|", pe, 100.0, "p99"), ("compute time", cp, None, None),
                                ("round trip (loopback)", rtt, 150.0, "median")):
        line = f"{label:22s} median {s['median']:7.1f} us, p99 {s['p99']:7.1f} us, max {s['max']:8.1f} us"
        if goal is not None and key is not None:
            line += f"   goal: {key} < {goal:g} us: {'met' if s[key] < goal else 'NOT met'}"
        print(line)
    frac = t["deadline_miss_fraction"]
    print(f"{'deadline misses':22s} {t['deadline_misses']} of {t['steps']} plant steps ({100 * frac:.3f} %; "
          f"{t['empty_slots']} empty slots)   goal: < 0.1 %: {'met' if frac < 0.001 else 'NOT met'}")
    pc = meta["plant_counters"]
    print(f"plant: commands received {pc['received']}, late {pc['late']}, lost {pc['lost']}, "
          f"refused {pc.get('refused', 0)}, overruns (ticks more than a period late) {pc['overruns']}")


if __name__ == "__main__":
    main()
