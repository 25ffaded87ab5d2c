"""SPIN's figures beside the explorer's, for the same runs (docs/spin.md).

    python3 bench/bench_spin.py                 # N = 3, N = 3 all-give-way, N = 4
    python3 bench/bench_spin.py --runs n3 --collapse

For each run: SPIN's safety check (stops at the first assertion violation), the same
check counting every violating configuration (``-DPER_CONFIGURATION``, ``pan -c0``),
the livelock check (non-progress cycles), and ``check-safety --engine explicit --json``
in a fresh process.  Prints one table; nothing is asserted (speed targets live here, not
in tests).  Figures are noisy on a shared machine: compare within one run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from models.lattice import parse_lattice
from resolvers.rules import load_rules

from checkers.explore.spin.promela import promela_model
from checkers.explore.spin.runner import LIVELOCK, SAFETY, run_check, spin_unavailable

ROOT = Path(__file__).resolve().parent.parent

RUNS = {
    "n3": (3, None),
    "n3-all-give-way": (3, ROOT / "docs" / "traces" / "rules-all-give-way.toml"),
    "n4": (4, None),
}


def explorer(n: int, rules: Path | None) -> dict:
    cmd = [sys.executable, "-m", "checkers.cli.check_safety", "--engine", "explicit", "--json", "--no-progress",
           "--n", str(n)] + (["--rules", str(rules)] if rules else [])
    started = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=ROOT, env={"PATH": ""})
    wall = time.perf_counter() - started
    doc = json.loads(proc.stdout)
    ex = doc.get("explorer", {})
    return {"wall": wall, "distinct": ex.get("distinct_states"), "generated": ex.get("states_generated"),
            "seconds": ex.get("explore_seconds"), "memory": ex.get("peak_memory_mb"), "outcomes": doc["outcomes"]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", nargs="+", choices=sorted(RUNS), default=list(RUNS))
    p.add_argument("--collapse", action="store_true", help="also the checks compiled with -DCOLLAPSE")
    args = p.parse_args()
    why = spin_unavailable()
    if why:
        print(f"bench_spin: {why}", file=sys.stderr)
        return 2
    lattice = parse_lattice("hex:2")
    print(f"{'run':<18} {'engine / check':<28} {'stored':>10} {'transitions':>12} {'memory MiB':>10} "
          f"{'search s':>8} {'compile s':>9}  result")
    for name in args.runs:
        n, rules_file = RUNS[name]
        rules = load_rules(rules_file)
        model = promela_model(lattice=lattice, n=n, rules=rules, fuel=20)
        variants = [(SAFETY, False, False), (SAFETY, True, False), (LIVELOCK, False, False)]
        if args.collapse:
            variants += [(SAFETY, True, True), (LIVELOCK, False, True)]
        with tempfile.TemporaryDirectory() as tmp:
            for check, count, collapse in variants:
                r = run_check(model, check=check, workdir=Path(tmp) / f"{check}{count}{collapse}", count=count,
                              collapse=collapse)
                st = r.stats
                label = f"spin {check}" + (" count" if count else "") + (" COLLAPSE" if collapse else "")
                result = (f"{st.errors} errors" if count else (r.error or "none")) + \
                    ("" if st.exhaustive and st.complete else "  (NOT exhaustive/complete)")
                print(f"{name:<18} {label:<28} {st.states_stored:>10,} {st.transitions:>12,} {st.memory_mb:>10.1f} "
                      f"{st.pan_seconds:>8.2f} {st.compile_seconds:>9.1f}  {result}")
        ex = explorer(n, rules_file)
        o = ex["outcomes"]
        print(f"{name:<18} {'explorer (explicit)':<28} {ex['distinct']:>10,} {ex['generated']:>12,} "
              f"{ex['memory']:>10.1f} {ex['seconds']:>8.2f} {'':>9}  LoS {o['loss_of_separation']}, fuel "
              f"{o['fuel_emergency']} (livelock {o['livelock']}); process {ex['wall']:.1f} s")
    print("explorer columns: distinct states, states generated, peak RSS of the process, explore seconds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
