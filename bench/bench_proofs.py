"""Solver times of the Z3 proofs: prove-pairwise per geometry, BMC per configuration and
symbolic; prove-step / prove-safety / prove-live (issue 13); and the SMT-LIB re-check of
each obligation by every installed solver (z3, cvc5).  Prints numbers; asserts nothing
(speed targets live here, not in tests).

    python3 bench/bench_proofs.py [--bmc-sample K] [--symbolic-depth D] [--all-n3]
    python3 bench/bench_proofs.py --only issue13 [--recheck-timeout S]
    python3 bench/bench_proofs.py --only issue31 [--pdr-timeout S] [--quick]
    python3 bench/bench_proofs.py --only terms [--states K]

``--only terms`` times building the SMT step of ``K`` concrete states (2 to 4 aircraft on
hex:2, from runs of the simulator) with :mod:`proofs.terms` and with Z3's public, coercing
constructors (``z3.If``, ``z3.And``, ...) put in their place, and checks the terms are the same.

``--only issue31`` prints the benchmark table of docs/proofs.md (obligation × method:
k-induction, PDR, BMC to the fuel horizon; verdict, time, invariant size) as Markdown.
"""

from __future__ import annotations

import argparse
import time

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from proofs.bmc import bmc_configurations, bmc_symbolic
from proofs.liveness import prove_live
from proofs.pairwise import prove_pairwise
from proofs.safety import prove_safety
from proofs.smtlib import logic_of, to_smt2
from proofs.solvers import check_smt2, installed_solvers
from proofs.step import prove_step
from resolvers.rules import DEFAULT_RULES


def _concrete_states(k: int):
    """``k`` (scenario, state) pairs with 2 to 4 aircraft airborne, from simulator runs on hex:2."""
    from models.dynamics import simulate
    from models.state import Scenario
    from resolvers.implicit import ImplicitResolver

    hex2, out = parse_lattice("hex:2"), []
    for n in (2, 3, 4):
        space = ConfigurationSpace(hex2, n)
        for index in space.sample_indices(k, n):
            scenario = Scenario.of(hex2, space.unrank(index))
            run = simulate(scenario, ImplicitResolver().policy(scenario), fuel=20)
            out += [(scenario, s) for s in run.states[:2] if len(s.airborne) >= 2]
    return out[:: max(1, len(out) // k)][:k]


def terms_figures(k: int) -> None:
    """CPU seconds to build the step of ``k`` concrete states, fast builders against z3's own."""
    from proofs import encoding
    from proofs.concrete import concrete_state
    from proofs.encoding import LatticeGeometry, transition
    from proofs.terms import PUBLIC as public

    cases = _concrete_states(k)
    fast = {name: getattr(encoding, name) for name in public}

    def build(builders):
        for name, f in builders.items():
            setattr(encoding, name, f)
        start = time.process_time()
        steps = [transition(LatticeGeometry(sc.lattice), DEFAULT_RULES, concrete_state(sc, st)) for sc, st in cases]
        return time.process_time() - start, steps

    def ids(steps):
        return [m.get_id() for step in steps for m in step.decision.moves]

    cpus = []
    try:
        build(fast)  # warm: imports, tables
        for _ in range(3):
            (f_cpu, f_steps), (p_cpu, p_steps) = build(fast), build(public)
            # both alive: equal ids are one term (an id is reused only once its term is freed)
            assert ids(f_steps) == ids(p_steps), "the builders made different terms"
            cpus.append((f_cpu, p_cpu))
    finally:
        for name, f in fast.items():
            setattr(encoding, name, f)
    f_cpu, p_cpu = (sorted(c[i] for c in cpus)[1] for i in (0, 1))
    print(f"the SMT step of {len(cases)} concrete states (2-4 aircraft, hex:2): proofs.terms {f_cpu:.2f} s CPU, "
          f"z3's coercing constructors {p_cpu:.2f} s (medians of 3); {p_cpu / f_cpu:.1f}x; same terms")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--bmc-sample", type=int, default=1000)
    p.add_argument("--symbolic-depth", type=int, default=3)
    p.add_argument("--all-n3", action="store_true", help="per-configuration BMC of all 13,840 N=3 configurations")
    p.add_argument("--only", choices=("all", "issue13", "issue31", "terms"), default="all")
    p.add_argument("--states", type=int, default=60, help="terms: concrete states to build (default 60)")
    p.add_argument("--recheck-timeout", type=float, default=300.0)
    p.add_argument("--pdr-timeout", type=float, default=120.0, help="issue31: Spacer's time per case (default 120 s)")
    p.add_argument("--quick", action="store_true", help="issue31: leave out the cases that take minutes")
    args = p.parse_args()
    if args.only == "terms":
        terms_figures(args.states)
        return
    if args.only == "issue31":
        issue31(args.pdr_timeout, quick=args.quick)
        return
    issue13(args.recheck_timeout)
    if args.only == "issue13":
        return
    for spec in ("hex:2", "para:5x4", "hex:4", None):
        lattice = None if spec is None else parse_lattice(spec)
        r = prove_pairwise(lattice=lattice, rules=DEFAULT_RULES)
        times = ", ".join(f"{o.name} {o.status} {o.seconds:.2f} s" for o in r.obligations)
        print(f"prove-pairwise {r.geometry:<16} {r.status:<8} {times}")
    hex2 = parse_lattice("hex:2")
    space = ConfigurationSpace(hex2, 3)
    indices = range(len(space)) if args.all_n3 else space.sample_indices(args.bmc_sample, 0)
    start = time.perf_counter()
    found = solver = 0.0
    count = 0
    for _, finding, seconds in bmc_configurations(
        lattice=hex2, rules=DEFAULT_RULES, configurations=(space.unrank(i) for i in indices), depth=20
    ):
        count += 1
        solver += seconds
        found += finding is not None
    wall = time.perf_counter() - start
    print(f"bmc per-configuration N=3 depth 20: {count} configurations, {int(found)} findings, "
          f"solver {solver:.1f} s ({1000 * solver / count:.1f} ms/config), wall {wall:.1f} s")
    for depth in range(1, args.symbolic_depth + 1):
        r = bmc_symbolic(lattice=hex2, rules=DEFAULT_RULES, n=3, depth=depth)
        print(f"bmc symbolic N=3 all 13,840 configurations depth {depth}: findings {len(r.findings)}, "
              f"clear depths {r.clear_depths}, {r.seconds:.1f} s")


def _timed(f, **kw):
    start = time.perf_counter()
    r = f(**kw)
    return r, time.perf_counter() - start


def issue13(recheck_timeout: float) -> None:
    hex2 = parse_lattice("hex:2")
    obligations = []
    for lattice, n in ((hex2, 2), (hex2, 3), (None, 2), (None, 3)):
        r, wall = _timed(prove_step, lattice=lattice, rules=DEFAULT_RULES, n=n)
        obligations.append(r.obligation)
        print(f"prove-step --n {n} {r.geometry:<16} {r.status:<15} solver {r.seconds:.2f} s, wall {wall:.2f} s")
    for lattice, n in ((hex2, 4), (None, 3)):
        r, wall = _timed(prove_safety, lattice=lattice, rules=DEFAULT_RULES, n=n)
        conf = "" if r.run is None else f" (configuration {r.run.scenario.configuration.index}, loss at t = {r.run.los.t})"
        print(f"prove-safety --n {n} {r.geometry:<16} {r.status}{conf}: solver {r.seconds:.2f} s, wall {wall:.2f} s; "
              + "; ".join(f"{q.name} {q.status} {q.seconds:.2f} s" for q in r.queries))
    r, wall = _timed(prove_live, lattice=None, rules=DEFAULT_RULES)
    obligations += list(r.smt)
    print(f"prove-live --n 2 {r.geometry:<16} {r.status}: solver {r.seconds:.2f} s, wall {wall:.2f} s")
    for ob in obligations:
        text = to_smt2(ob)
        answers = [check_smt2(text, solver=s, timeout=recheck_timeout) for s in installed_solvers()]
        print(f"re-check {ob.name:<28} {logic_of(ob):<7} z3 said {ob.expected:<6} "
              + ", ".join(f"{a.solver} {a.verdict} {a.seconds:.2f} s" for a in answers))


def _cell(r, wall: float) -> str:
    verdict = r.status
    if r.status == "refuted" and r.run is not None:
        verdict += f" (configuration {r.run.scenario.configuration.index}, t = {r.run.los.t})"
    if r.status == "unknown" and r.reason:
        verdict += " (" + r.reason.split(";")[0].split(" (")[0][:60] + ")"
    size = "" if r.invariant_size is None else f", invariant {r.invariant_size[0]} lemmas / {r.invariant_size[1]} terms"
    return f"{verdict}, {wall:.0f} s{size}"


def issue31(pdr_timeout: float, *, quick: bool = False) -> None:
    """The issue-31 table: each case by each method, on this machine, wall-clock seconds."""
    from proofs.safety import prove_by_bmc, prove_by_pdr, prove_delays, prove_kind

    hex2, hex3 = parse_lattice("hex:2"), parse_lattice("hex:3")
    cases = [("hex:2, N = 2", hex2, 2), ("hex:2, N = 3", hex2, 3), ("hex:2, N = 4", hex2, 4),
             ("hex:3, N = 3", hex3, 3), ("plane, K = 3", None, 3)]
    if quick:
        cases = [c for c in cases if c[0] in ("hex:2, N = 2", "hex:2, N = 4", "plane, K = 3")]
    print("| case | k-induction | PDR (Spacer) | BMC to t = F = 20 |")
    print("|---|---|---|---|")
    for label, lattice, n in cases:
        cells = []
        for method in ("kind", "pdr", "bmc"):
            if lattice is None and method != "kind":
                cells.append("n/a (finite lattices only)")
                continue
            start = time.perf_counter()
            if method == "kind":
                r = prove_kind(lattice=lattice, rules=DEFAULT_RULES, n=n, max_depth=1, max_ctis=20)
            elif method == "pdr":
                r = prove_by_pdr(lattice=lattice, rules=DEFAULT_RULES, n=n, timeout=pdr_timeout)
            else:
                r = prove_by_bmc(lattice=lattice, rules=DEFAULT_RULES, n=n)
            cells.append(_cell(r, time.perf_counter() - start))
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    start = time.perf_counter()
    r = prove_delays(lattice=hex2, rules=DEFAULT_RULES, n=2, budget=1)
    schedule = "" if r.schedule is None else f", delays {[list(d) for d in r.schedule]}"
    print(f"| hex:2, N = 2, at most 1 delay | n/a (no delays in the encoding) | n/a (no delays in the encoding) | "
          f"{_cell(r, time.perf_counter() - start)}{schedule} |")


if __name__ == "__main__":
    main()
