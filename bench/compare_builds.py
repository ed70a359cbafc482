#!/usr/bin/python3
"""Two builds of sdtk against each other on the same workloads, in the same run.

The workloads of each build run alternately (before, after, before, ...), so that a change in
the machine's load falls on both; the table gives per workload the median of each build and
the ratio after / before. With --callgrind each compute-bound workload also runs once per
build under `valgrind --tool=callgrind` and its instruction count (Ir) is compared: unlike
the times it does not depend on the load.

Workloads (each where the build has the program):
  compare/<name>     bench_compare's Google Benchmark cases (real time per iteration)
  fit_motor/<n>      bench_identify's median fit time of an n-sample simulated log
  sdtk compare       the whole default `sdtk compare` (wall time)
  sdtk identify      `sdtk identify examples/motor_log.csv` (wall time)

Usage: compare_builds.py BEFORE_BUILD AFTER_BUILD [--rounds 3] [--callgrind] [--source DIR]
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

# Google Benchmark names a case with its settings (BM_DefaultCompare/iterations:3/real_time):
# "BM_DefaultCompare$" matched nothing, so the whole compare was missing from the table.
COMPARE_FILTER = "BM_DefaultCompare/|WithoutSimulation|MarginsH2|LabRateNonlinear"


def run(cmd, **kw):
    return subprocess.run(["nice", "-n", "10", *cmd], capture_output=True, text=True, **kw)


def timed_workloads(build, source):
    """{workload: seconds} of one round of `build`."""
    out = {}
    b = pathlib.Path(build)
    if (b / "bench/bench_compare").exists():
        r = run([str(b / "bench/bench_compare"), f"--benchmark_filter={COMPARE_FILTER}", "--benchmark_format=json"])
        scale = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
        for bm in json.loads(r.stdout)["benchmarks"]:
            out["compare/" + bm["name"]] = bm["real_time"] * scale[bm["time_unit"]]
    if (b / "bench/bench_identify").exists():
        r = run([str(b / "bench/bench_identify"), "30001", "0"])
        for line in r.stdout.splitlines()[1:]:
            f = line.split()  # samples, log [s], runs, median [s], ...; the table's rows only
            if len(f) == 9 and f[0].isdigit() and f[2].isdigit():
                out[f"fit_motor/{f[0]}"] = float(f[3])
    sdtk = b / "apps/sdtk"
    if sdtk.exists():
        for name, args in (("sdtk compare", ["compare"]),
                           ("sdtk identify", ["identify", str(pathlib.Path(source) / "examples/motor_log.csv")])):
            t0 = time.perf_counter()
            r = run([str(sdtk), *args], cwd="/tmp")
            if r.returncode == 0:
                out[name] = time.perf_counter() - t0
    return out


def instructions(build):
    """{workload: Ir} under callgrind."""
    b = pathlib.Path(build)
    cases = {
        "compare (without simulation, margins)": [str(b / "bench/bench_compare"),
                                                  "--benchmark_filter=WithoutSimulation|MarginsH2"],
        "fit_motor (1000 and 10000 samples, 5 fits each)": [str(b / "bench/bench_identify"), "10000", "0"],
    }
    out = {}
    for name, cmd in cases.items():
        if not pathlib.Path(cmd[0]).exists():
            continue
        r = run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", *cmd])
        for line in r.stderr.splitlines():
            if "Collected :" in line:
                out[name] = int(line.split()[-1])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--callgrind", action="store_true")
    ap.add_argument("--source", default=str(pathlib.Path(__file__).resolve().parent.parent))
    a = ap.parse_args()
    times = {"before": {}, "after": {}}
    loads = []
    for _ in range(a.rounds):
        for side in ("before", "after"):
            for k, v in timed_workloads(getattr(a, side), a.source).items():
                times[side].setdefault(k, []).append(v)
            loads.append(os.getloadavg()[0])
    print(f"{a.rounds} alternating rounds, load average {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores\n")
    print("| workload | before, median [s] | after, median [s] | after / before |")
    print("| --- | ---: | ---: | ---: |")
    for k in sorted(set(times["before"]) & set(times["after"])):
        mb, ma = statistics.median(times["before"][k]), statistics.median(times["after"][k])
        print(f"| {k} | {mb:.4g} | {ma:.4g} | {ma / mb:.3f} |")
    if a.callgrind:
        ib, ia = instructions(a.before), instructions(a.after)
        print("\n| workload (callgrind) | before [Ir] | after [Ir] | after / before |")
        print("| --- | ---: | ---: | ---: |")
        for k in sorted(set(ib) & set(ia)):
            print(f"| {k} | {ib[k]:,} | {ia[k]:,} | {ia[k] / ib[k]:.4f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
