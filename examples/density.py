"""P(loss of separation) against traffic density (aircraft per vertex), hex:2 .. hex:8 (docs/scale.md).

Each point is ``check-safety --smc --epsilon E --confidence 0.95 --seed 1`` on hex:R with
N = round(d · V) aircraft: the paper's table and the collaborative round with the compiled
kernel (E = 0.01, 18,445 samples), the most delay-robust table of docs/design.md (no
following: the kernel refuses it, so the reference simulator flies it; E = 0.03, 2,050
samples).  Besides the Okamoto interval, each row keeps the Clopper–Pearson interval of
its counts (95 %), the sharper one at small P.

    python examples/density.py docs/scale/density.jsonl   # appends; points already there are skipped

hex:2 to hex:4 at every density; hex:5 to hex:8 at 0.02, 0.05, 0.1, 0.2 and 0.3 with half the
precision (E = 0.02, resp. 0.05 for the simulator), since this machine was shared.  The
collaborative round above density 0.2 is left out from hex:4 on: its backtracking search
grows with the aircraft in one conflict cluster (hex:4, N = 24: about 30 ms per
configuration against 0.05 ms for the paper's table, so 18,445 samples would take 9 minutes).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from checkers import check_safety
from checkers.smc.stats import clopper_pearson

DENSITIES = (0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.4)
RADII = range(2, 9)
ROBUST = Path(__file__).resolve().parent.parent / "docs" / "design-robustness" / "most-robust.toml"
TABLES = (("paper", dict(resolver="implicit"), 0.01), ("collaborative", dict(resolver="collaborative"), 0.01),
          ("most-robust", dict(resolver="implicit", rules=str(ROBUST)), 0.03))


LARGE = (0.02, 0.05, 0.1, 0.2, 0.3)


def main(out: str) -> None:
    path = Path(out)
    done = set()
    if path.exists():
        done = {(r["lattice"], r["n"], r["table"]) for r in map(json.loads, path.read_text().splitlines())}
    for radius in RADII:
        vertices = 3 * radius * radius + 3 * radius + 1
        origins = 12 if radius == 2 else vertices  # hex:2: only 12 vertices have a plan of length >= 4
        large = radius >= 5
        ns = sorted({max(2, min(origins, round(d * vertices))) for d in (LARGE if large else DENSITIES)})
        for n in ns:
            for name, options, eps in TABLES:
                if (f"hex:{radius}", n, name) in done or radius >= 4 and name == "collaborative" and n / vertices > 0.21:
                    continue
                eps = 2 * eps if large else eps
                start = time.perf_counter()
                s = check_safety(n, lattice=f"hex:{radius}", smc=True, epsilon=eps, confidence=0.95, seed=1,
                                 **options).to_dict()
                e = s["estimate"]
                los = s["outcomes"]["loss_of_separation"]
                row = ({"lattice": f"hex:{radius}", "vertices": vertices, "n": n, "density": n / vertices,
                             "table": name, "samples": e["samples"], "loss_of_separation": los,
                             "fuel_emergency": s["outcomes"]["fuel_emergency"],
                             "p_los": e["p_loss_of_separation"], "okamoto": e["interval"],
                             "clopper_pearson": list(clopper_pearson(successes=los, samples=e["samples"], delta=0.05)),
                             "engine": s["engine"], "seconds": round(time.perf_counter() - start, 2)})
                with path.open("a") as f:
                    f.write(json.dumps(row) + "\n")
                print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "density.jsonl")
