"""Benchmark: worst case over delays (SPEC §10) on the compiled kernel against a plain-Python re-run per schedule.

A benchmark, not a test: numbers depend on the machine and its load.  On a shared
machine every time measured is an upper bound; the ratios are measured in the same run.

    python3 bench/bench_delays.py rates   [--n 2-6] [--budget 1] [--plain 300] [--workers 2]
    python3 bench/bench_delays.py process [--n 4] [--budget 1] [--workers 2]   # whole process, /usr/bin/time -v
    python3 bench/bench_delays.py figures [--n 2-6] [--k2 3] [--out FILE.json]
    python3 bench/bench_delays.py plain   [--n 2-6] [--plain 300]   # the plain-Python baseline alone

``rates``: the kernel over every configuration of each N (delays, ``--budget`` K), wall
and CPU time (``time.process_time``: all threads), the one-delay schedules it covers and
the schedules it flew; then the plain-Python baseline on ``--plain`` sampled configurations
of the same N: :func:`models.disturbance.fly` for the undisturbed run and once more per
one-delay schedule ``(t, i)`` from ``t = 0`` (no sharing), CPU time per configuration,
**extrapolated** to the whole space (said so in the output).

``process``: the whole process of an exhaustive ``--delays`` check, measured by
``/usr/bin/time -v`` (wall, user + sys, maximum resident size).  It runs ``check-safety
--n N --delays K --engine kernel`` when that command knows ``--delays``, else the same
work through the kernel's API (the undisturbed summary plus :func:`robust_summary`).

``figures``: the robustness figures of SPEC §10 with the paper's table (implicit,
collaborative): delays K = 1 for every ``--n``, K = 2 for N = ``--k2``, one non-compliant
aircraft; JSON with ``--out``.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

from models.disturbance import Delays, NonCompliance, fly
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.explore import kernel
from checkers.explore.kernel.disturbance import ensure_disturbance_compiled, robust_summary

ROOT = Path(__file__).resolve().parents[1]

FUEL = 20


def _ns(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def plain_python_rate(space, resolver, indices) -> tuple[float, int]:
    """CPU seconds per configuration of a plain re-run per one-delay schedule; schedules flown."""
    runs = 0
    start = time.process_time()
    for i in indices:
        sc = Scenario.of(space.lattice, space.unrank(i))
        policy = resolver.policy(sc)
        base = fly(sc, policy, fuel=FUEL)
        runs += 1
        for t in range(base.end_t):
            for k in base.states[t].airborne:
                fly(sc, policy, fuel=FUEL, schedule=[(t, k)])
                runs += 1
    return (time.process_time() - start) / len(indices), runs


def rates(args) -> None:
    lattice = parse_lattice(args.lattice)
    resolver = make_resolver(args.resolver)
    ensure_disturbance_compiled()
    print(f"{args.resolver}, {args.lattice}, fuel {FUEL}, delays K = {args.budget}, kernel on {args.workers} thread(s); "
          f"plain Python on {args.plain} sampled configurations, EXTRAPOLATED to the space")
    print("| N | configurations | one-delay schedules | schedules flown | LoS witness | FE witness | robust | "
          "kernel wall s | kernel CPU s | kernel µs/config (CPU) | plain µs/config (CPU) | plain s (extrapolated) "
          "| ratio (CPU) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in _ns(args.n):
        space = ConfigurationSpace(lattice, n)
        w0, c0 = time.perf_counter(), time.process_time()
        s = robust_summary(space, resolver, fuel=FUEL, disturbance=Delays(args.budget), workers=args.workers)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        k = min(args.plain, len(space))
        per, _ = plain_python_rate(space, resolver, space.sample_indices(k, seed=n))
        kern = cpu / len(space)
        print(f"| {n} | {len(space):,} | {s.one_delay_schedules:,} | {s.schedules_flown:,} | {s.loss_of_separation:,} | "
              f"{s.fuel_emergency:,} | {s.robust:,} | {wall:.1f} | {cpu:.1f} | {1e6 * kern:.1f} | {1e6 * per:.0f} | "
              f"{per * len(space):,.0f} | {per / kern:.0f}× |", flush=True)
    print(f"peak memory {_peak_mib():.0f} MiB")


def plain(args) -> None:
    lattice = parse_lattice(args.lattice)
    resolver = make_resolver(args.resolver)
    print(f"plain Python: models.disturbance.fly per one-delay schedule from t = 0, {args.plain} sampled "
          "configurations per N, CPU time; the whole-space figure is EXTRAPOLATED")
    print("| N | configurations | runs per configuration | plain µs/config (CPU) | plain s for the space (extrapolated) |")
    print("|---|---|---|---|---|")
    for n in _ns(args.n):
        space = ConfigurationSpace(lattice, n)
        k = min(args.plain, len(space))
        per, runs = plain_python_rate(space, resolver, space.sample_indices(k, seed=n))
        print(f"| {n} | {len(space):,} | {runs / k:.1f} | {1e6 * per:,.0f} | {per * len(space):,.0f} |", flush=True)


def _child(args) -> None:
    """The work of ``check-safety --n N --delays K`` through the kernel API (for ``process``)."""
    space = ConfigurationSpace(parse_lattice(args.lattice), args.n)
    resolver = make_resolver(args.resolver)
    u = kernel.summarise(space, resolver, fuel=FUEL, workers=args.workers)
    s = robust_summary(space, resolver, fuel=FUEL, disturbance=Delays(args.budget), workers=args.workers)
    print(json.dumps({"configurations": u.tally.configurations, "undisturbed": dict(u.tally.outcomes),
                      "robustness": s.as_dict(), "one_delay_schedules": s.one_delay_schedules}))


def _has_delays_option() -> bool:
    out = subprocess.run([sys.executable, "-m", "checkers.cli.check_safety", "--help"], cwd=ROOT,
                         capture_output=True, text=True)
    return "--delays" in out.stdout


def process(args) -> None:
    if _has_delays_option():
        cmd = [sys.executable, "-m", "checkers.cli.check_safety", "--n", str(args.n), "--delays", str(args.budget),
               "--engine", "kernel", "--json", "--no-progress", "--workers", str(args.workers)]
    else:
        cmd = [sys.executable, str(Path(__file__).resolve()), "_child", "--n", str(args.n), "--budget",
               str(args.budget), "--workers", str(args.workers), "--resolver", args.resolver]
    print("command:", " ".join(cmd[1:]))
    for _ in range(args.repeat):
        out = subprocess.run(["/usr/bin/time", "-v", *cmd], cwd=ROOT, capture_output=True, text=True)
        err = out.stderr

        def field(name: str) -> str:
            m = re.search(rf"{re.escape(name)}: (.*)", err)
            return m.group(1).strip() if m else "?"

        print(f"  exit {out.returncode}; wall {field('Elapsed (wall clock) time (h:mm:ss or m:ss)')}, "
              f"user {field('User time (seconds)')} s, sys {field('System time (seconds)')} s, "
              f"max RSS {int(field('Maximum resident set size (kbytes)')) / 1024:.0f} MiB")
        try:
            doc = json.loads(out.stdout)
            keep = ("configurations", "outcomes", "robustness", "kernel", "elapsed_seconds")
            print("  " + json.dumps({k: doc[k] for k in keep if k in doc}))
        except ValueError:
            print("  " + (out.stdout.strip() or err)[-400:])


def figures(args) -> None:
    lattice = parse_lattice(args.lattice)
    ensure_disturbance_compiled()
    rows = []
    cases = [(n, 1) for n in _ns(args.n)] + [(n, 2) for n in _ns(args.k2)]
    for name in ("implicit", "collaborative"):
        resolver = make_resolver(name)
        for n, budget in cases:
            space = ConfigurationSpace(lattice, n)
            w0 = time.perf_counter()
            s = robust_summary(space, resolver, fuel=FUEL, disturbance=Delays(budget), workers=args.workers)
            row = {"resolver": name, "n": n, "kind": "delay", "budget": budget, **s.as_dict(),
                   "witness_sizes": s.witness_sizes, "first": s.first_violation, "undisturbed": s.undisturbed,
                   "wall_s": round(time.perf_counter() - w0, 1)}
            rows.append(row)
            print(json.dumps(row), flush=True)
        for n in sorted({n for n, _ in cases}):
            space = ConfigurationSpace(lattice, n)
            w0 = time.perf_counter()
            s = robust_summary(space, resolver, fuel=FUEL, disturbance=NonCompliance(None), workers=args.workers)
            row = {"resolver": name, "n": n, "kind": "noncompliant", **s.as_dict(), "first": s.first_violation,
                   "wall_s": round(time.perf_counter() - w0, 1)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("rates", "process", "figures", "plain", "_child"):
        p = sub.add_parser(name)
        p.add_argument("--lattice", default="hex:2")
        p.add_argument("--resolver", default="implicit")
        p.add_argument("--workers", type=int, default=2)
        p.add_argument("--budget", type=int, default=1)
        if name in ("process", "_child"):
            p.add_argument("--n", type=int, default=4)
            p.add_argument("--repeat", type=int, default=1)
        else:
            p.add_argument("--n", default="2-6")
        p.add_argument("--plain", type=int, default=300)
        p.add_argument("--k2", default="3")
        p.add_argument("--out")
    args = ap.parse_args()
    {"rates": rates, "process": process, "figures": figures, "plain": plain, "_child": _child}[args.cmd](args)


if __name__ == "__main__":
    main()
