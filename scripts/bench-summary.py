#!/usr/bin/env python3
"""Prints the median rows of Google Benchmark JSON files as a Markdown table.

usage: scripts/bench-summary.py runs/bench/bench_physics.json [...]
Rows: benchmark, median wall time, median CPU time, and any user counters (e.g. items/s).
"""
import json
import sys

# Keys of a Google Benchmark JSON row that are not user counters.
NOT_COUNTERS = {"name", "family_index", "per_family_instance_index", "run_name", "run_type",
                "repetitions", "repetition_index", "threads", "iterations", "real_time",
                "cpu_time", "time_unit", "aggregate_name", "aggregate_unit", "label"}


def fmt_time(value, unit):
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[unit]
    seconds = value * scale
    for name, s in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if seconds >= s:
            return f"{seconds / s:.3g} {name}"
    return f"{seconds / 1e-9:.3g} ns"


def main(paths):
    print("| benchmark (label) | wall (median) | CPU (median) | counters |")
    print("|---|---|---|---|")
    for path in paths:
        try:
            with open(path) as f:
                data = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            sys.exit(f"error: {path}: cannot read benchmark JSON ({e})")
        benchmarks = data.get("benchmarks", [])
        has_aggregates = any(b.get("run_type") == "aggregate" for b in benchmarks)
        for b in benchmarks:
            # With repetitions, only the median aggregate; without, every run.
            if has_aggregates and b.get("aggregate_name") != "median":
                continue
            counters = ", ".join(f"{k} {v:.4g}" for k, v in b.items()
                                 if k not in NOT_COUNTERS and isinstance(v, (int, float)))
            name = b["name"].removesuffix("_median")
            label = b.get("label", "")
            if label:
                name += f" ({label if len(label) <= 48 else label[:45] + '...'})"
            unit = b.get("time_unit", "ns")
            print(f"| {name} | {fmt_time(b['real_time'], unit)} | "
                  f"{fmt_time(b['cpu_time'], unit)} | {counters} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: bench-summary.py FILE.json [FILE.json ...]")
    main(sys.argv[1:])
