"""Resolver plug-ins (SPEC §12): loading, the view, every plug-in error, engines, the example's counts.

The example plug-in (``examples/plugins/aam_hover``) is flown here by a plain loop of this
file's own — its own step, separation, landing, livelock and fuel rule, straight from SPEC
§3/§11 — and the toolkit's counts must equal the loop's, configuration by configuration.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path
from types import SimpleNamespace

import pytest

from models.lattice import NO_VERTEX, parse_lattice
from models.navigation import initial_direction, nominal_direction
from models.traffic import ConfigurationSpace
from resolvers.plugin import RECHECK_ONE_IN, PluginError, PluginResolver, load_plugin, wrap_plugin
from resolvers.registry import make_resolver

from checkers import check_safety
from checkers.cli.check_safety import main as check_safety_main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_FILE = ROOT / "examples" / "plugins" / "aam_hover" / "__init__.py"
EXAMPLE = f"{EXAMPLE_FILE}:GiveWayByHovering"


# -- the plain loop -------------------------------------------------------------------------
def _plain_view(lattice, aircraft):
    """A view built by hand from SPEC §12's names (not the toolkit's classes)."""
    coords = lattice.coords
    ids = {c: v for v, c in enumerate(coords)}

    def step(v, d):
        u = lattice.neighbours[ids[tuple(v)] * 6 + d]
        return None if u == NO_VERTEX else coords[u]

    lat = SimpleNamespace(vertices=frozenset(coords), step=step, dist=lambda u, v: lattice.dist(ids[tuple(u)], ids[tuple(v)]))
    nominal = {k: nominal_direction(lattice, p, h, d) for k, p, h, d in aircraft}
    listed = tuple(SimpleNamespace(index=k, position=coords[p], destination=coords[d], heading=h)
                   for k, p, h, d in aircraft)
    return SimpleNamespace(lattice=lat, aircraft=listed, nominal=nominal.__getitem__)


def _plain_outcome(lattice, plugin, plans, fuel=20):
    """One configuration flown by this file's own loop: ``(outcome, flown)`` (SPEC §3, §8, §11)."""
    n = len(plans)
    pos = [o for o, _ in plans]
    head = [initial_direction(lattice, o, d) for o, d in plans]
    landed = [None] * n
    seen = {}
    t = 0
    while True:
        airborne = [k for k in range(n) if landed[k] is None]
        if not airborne:
            break
        state = tuple((pos[k], head[k]) if landed[k] is None else None for k in range(n))
        if state in seen:
            return "fuel_emergency", None  # a livelock
        seen[state] = t
        answer = plugin.decide(_plain_view(lattice, [(k, pos[k], head[k], plans[k][1]) for k in airborne]))
        new = {}
        for k in airborne:
            move = answer[k]
            new[k] = pos[k] if move == "hold" else lattice.neighbours[pos[k] * 6 + move]
        t += 1
        for i in airborne:
            for j in airborne:
                if i < j and (new[i] == new[j] or (new[i] == pos[j] and new[j] == pos[i] and new[i] != pos[i])):
                    return ("loss_of_separation" if t <= fuel else "fuel_emergency"), None
        for k in airborne:
            if answer[k] != "hold":
                head[k] = answer[k]
            pos[k] = new[k]
            if pos[k] == plans[k][1]:
                landed[k] = t
    if max(landed) > fuel:
        return "fuel_emergency", None
    return "safe", tuple(landed)


@pytest.fixture(scope="module")
def example():
    return load_plugin(EXAMPLE)


def _plain_tally(plugin, n):
    lattice = parse_lattice("hex:2")
    counts = {"safe": 0, "loss_of_separation": 0, "fuel_emergency": 0}
    ratio_sum, aircraft = 0.0, 0
    flown_of = {}
    for conf in ConfigurationSpace(lattice, n, min_len=4):
        plans = [(p.origin, p.destination) for p in conf.plans]
        outcome, flown = _plain_outcome(lattice, plugin, plans)
        counts[outcome] += 1
        flown_of[conf.index] = outcome
        if flown is not None:
            for (o, d), f in zip(plans, flown):
                ratio_sum += f / lattice.dist(o, d)
                aircraft += 1
    return counts, flown_of, ratio_sum, aircraft


@pytest.mark.parametrize("n", [2, 3])  # N = 3: 7 s idle, 17 s loaded (the plain loop is most of it)
def test_example_counts_equal_its_plain_loop(example, n, tmp_path):
    counts, outcome_of, ratio_sum, aircraft = _plain_tally(example.plugin, n)
    assert sum(counts.values()) == {2: 1_050, 3: 13_840}[n]
    assert counts["loss_of_separation"] > 0 and counts["safe"] > 0  # the example is not trivially safe
    results = tmp_path / "r.jsonl"
    report = check_safety(n=n, resolver=EXAMPLE, results=str(results))
    assert report.engine == "explicit"
    assert report.outcomes["safe"] == counts["safe"]
    assert report.outcomes["loss_of_separation"] == counts["loss_of_separation"]
    assert report.outcomes["fuel_emergency"] == counts["fuel_emergency"]
    records = [json.loads(line) for line in results.read_text().splitlines()]
    assert len(records) == len(outcome_of)
    assert all(r["outcome"] == outcome_of[r["index"]] for r in records)
    if counts["fuel_emergency"] == 0:  # inefficiency pooled over the safe aircraft (SPEC §8)
        assert report.to_dict()["inefficiency"] == pytest.approx(ratio_sum / aircraft, abs=1e-12)


def test_example_figures_pinned(example):
    """The example's figures, pinned so a change to the plug-in path shows (the plain loop agrees)."""
    report = check_safety(n=2, resolver=EXAMPLE)
    assert report.outcomes == {"safe": 984, "loss_of_separation": 66, "fuel_emergency": 0, "livelock": 0, "late": 0}


def test_simulate_engine_agrees_with_explicit():
    a = check_safety(n=2, resolver=EXAMPLE, engine="explicit").outcomes
    b = check_safety(n=2, resolver=EXAMPLE, engine="simulate").outcomes
    assert a == b


# -- loading ----------------------------------------------------------------------------------
def test_three_ways_of_naming_give_the_same_resolver(monkeypatch):
    import sys

    monkeypatch.syspath_prepend(str(EXAMPLE_FILE.parent.parent))
    sys.modules.pop("aam_hover", None)
    by_module = make_resolver("aam_hover:GiveWayByHovering")
    by_path = make_resolver(EXAMPLE)
    ep = SimpleNamespace(name="hover", value="aam_hover:GiveWayByHovering",
                         load=lambda: __import__("aam_hover").GiveWayByHovering)
    monkeypatch.setattr("resolvers.plugin._entry_points", lambda: [ep])
    by_entry = make_resolver("hover")
    assert all(isinstance(r, PluginResolver) for r in (by_module, by_path, by_entry))
    assert by_entry.name == "hover" and by_module.name == "aam_hover:GiveWayByHovering"
    assert by_path.name == EXAMPLE  # absolute: check-trace finds it from any directory
    outcomes = [check_safety(n=2, resolver=r).outcomes for r in (by_module, by_path, by_entry)]
    assert outcomes[0] == outcomes[1] == outcomes[2]


def test_entry_point_found_by_importlib_metadata(tmp_path, monkeypatch, capsys):
    """A real entry point: a dist-info folder on sys.path, read by importlib.metadata (as pip installs one)."""
    import shutil
    import sys

    shutil.copytree(EXAMPLE_FILE.parent, tmp_path / "aam_hover_ep")
    info = tmp_path / "aam_hover_ep-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: aam-hover-ep\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[aam_verify.resolvers]\nhover-ep = aam_hover_ep:GiveWayByHovering\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "aam_hover_ep", raising=False)
    code = check_safety_main(["--no-progress", "--json", "--n", "2", "--resolver", "hover-ep"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["resolver"] == "hover-ep" and summary["outcomes"]["loss_of_separation"] == 66


def test_an_instance_is_taken_by_the_api(example):
    instance = type(example.plugin)()
    report = check_safety(n=2, resolver=instance)
    assert report.outcomes == check_safety(n=2, resolver=EXAMPLE).outcomes
    assert wrap_plugin(instance).name.startswith("aam_plugin_") or wrap_plugin(instance).name.startswith("<")
    # --all-priorities names the instance's resolver in its own summary (it once raised NameError)
    every = check_safety(n=2, resolver=instance, all_priorities=True, sample=4)
    assert every.to_dict()["resolver"] == wrap_plugin(instance).name and every.configurations == 4


def test_api_refuses_what_is_not_a_resolver():
    from models.errors import OptionError

    with pytest.raises(OptionError, match="resolver object"):
        check_safety(n=2, resolver=42)
    with pytest.raises(PluginError, match="no file"):
        check_safety(n=2, resolver="nowhere.py:R")


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _write(folder: Path, body: str, name: str = "mine.py") -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(body))
    return path


def _main_error(capsys, *argv) -> str:
    code = check_safety_main(["--no-progress", *argv])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("spec, words", [
    ("nowhere/missing.py:R", "no file nowhere/missing.py"),
    ("no_such_module_xyz:R", "no module named 'no_such_module_xyz'"),
    ("mine.py:Absent", "mine.py has no class 'Absent'"),
    ("mine.py:NoDecide", "NoDecide has no decide(view) method"),
    ("mine.py:Fails", "building Fails() raised RuntimeError: no licence"),
    ("broken.py:R", "importing broken.py raised NameError"),
    ("not_an_entry_point", "unknown resolver 'not_an_entry_point'"),
])
def test_load_errors_are_one_line(plugin_dir, capsys, spec, words):
    _write(plugin_dir, """
        class NoDecide:
            pass

        class Fails:
            def __init__(self):
                raise RuntimeError("no licence")

            def decide(self, view):
                return {}
    """)
    _write(plugin_dir, "undefined_name\n", "broken.py")
    line = _main_error(capsys, "--n", "2", "--resolver", spec)
    assert words in line


# -- plug-in errors ------------------------------------------------------------------------------
BAD = """
    class OffLattice:
        def decide(self, view):
            # aircraft 0 flies its nominal move; aircraft 1 flies on in direction 0 for ever
            return {a.index: (view.nominal(a.index) if a.index == 0 else 0) for a in view.aircraft}

    class Missing:
        def decide(self, view):
            return {a.index: view.nominal(a.index) for a in view.aircraft[:1]}

    class Extra:
        def decide(self, view):
            return {**{a.index: view.nominal(a.index) for a in view.aircraft}, 7: 0}

    class BadValue:
        def decide(self, view):
            return {a.index: "north" for a in view.aircraft}

    class NotAMapping:
        def decide(self, view):
            return [0, 1]

    class Raises:
        def decide(self, view):
            return {a.index: 1 // 0 for a in view.aircraft}

    class Multiline:
        def decide(self, view):
            raise ValueError("first line\\nsecond line")

    class BadMapping:
        def decide(self, view):
            import collections.abc

            class Broken(collections.abc.Mapping):
                def __getitem__(self, key):
                    raise RuntimeError("broken mapping")

                def __iter__(self):
                    return iter(())

                def __len__(self):
                    return 2

            return Broken()

    class BadRepr:
        def decide(self, view):
            class Odd:
                def __repr__(self):
                    raise RuntimeError("no repr")

            return {a.index: Odd() for a in view.aircraft}

    class Impure:
        calls = 0

        def decide(self, view):
            Impure.calls += 1
            return {a.index: ("hold" if Impure.calls % 2 else view.nominal(a.index)) for a in view.aircraft}
"""


@pytest.mark.parametrize("cls, words", [
    ("OffLattice", "aircraft 1: move 0 from"),
    ("Missing", "aircraft 1: missing from the answer"),
    ("Extra", "aircraft 7: an extra aircraft in the answer"),
    ("BadValue", "aircraft 0: bad value 'north'"),
    ("NotAMapping", "every aircraft: decide returned [0, 1], not a mapping"),
    ("Raises", "decide raised ZeroDivisionError: integer division or modulo by zero"),
    ("Impure", "two different answers for the same state"),
    ("Multiline", "decide raised ValueError: first line second line"),
    ("BadMapping", "every aircraft: reading the answer raised RuntimeError: broken mapping"),
    ("BadRepr", "aircraft 0: bad value <Odd>"),
])
def test_plugin_errors_are_one_line_naming_plugin_configuration_step_aircraft(plugin_dir, capsys, cls, words):
    _write(plugin_dir, BAD)
    line = _main_error(capsys, "--n", "2", "--resolver", f"mine.py:{cls}", "--engine", "explicit")
    assert line.startswith(f"check-safety: error: plug-in mine.py:{cls}: configuration "), line
    assert ", t = " in line and "aircraft" in line, line
    assert words in line, line


def test_off_lattice_names_the_exact_step(plugin_dir, capsys):
    """Aircraft 1 of configuration 0 flies direction 0 from its origin until it leaves the lattice."""
    _write(plugin_dir, BAD)
    line = _main_error(capsys, "--n", "2", "--resolver", "mine.py:OffLattice", "--engine", "simulate")
    lattice = parse_lattice("hex:2")
    conf = ConfigurationSpace(lattice, 2, min_len=4).unrank(0)
    v, t = conf.plans[1].origin, 0
    while lattice.neighbours[v * 6] != NO_VERTEX:
        v, t = lattice.neighbours[v * 6], t + 1
    assert f"configuration 0, t = {t}, aircraft 1: move 0 from {lattice.coords[v]} is off the lattice" in line


def test_impure_found_on_the_documented_sample(plugin_dir):
    """The re-check asks every view whose key hashes to 0 mod RECHECK_ONE_IN, and no other."""
    _write(plugin_dir, """
        class Counting:
            def __init__(self):
                self.calls = 0

            def decide(self, view):
                self.calls += 1
                return {a.index: view.nominal(a.index) for a in view.aircraft}
    """)
    resolver = load_plugin("mine.py:Counting")
    check_safety(n=2, resolver=resolver)
    distinct = sum(len(m) for m in resolver._memo.values())
    sampled = sum(hash(k) % RECHECK_ONE_IN == 0 for m in resolver._memo.values() for k in m)
    assert distinct > 1000 and sampled > 0
    assert resolver.rechecked == sampled
    assert resolver.plugin.calls == resolver.asked == distinct + sampled


def test_view_names_and_types(example):
    """SPEC §12's names and types, seen from inside decide (which then answers as the example)."""
    seen = []

    class Probe:
        def decide(self, view):
            assert type(view.lattice.vertices) is frozenset and len(view.lattice.vertices) == 19
            assert all(type(v) is tuple and all(type(x) is int for x in v) for v in view.lattice.vertices)
            assert type(view.aircraft) is tuple
            for a in view.aircraft:
                for v in (a.position, a.destination):
                    assert type(v) is tuple and len(v) == 2 and all(type(x) is int for x in v)
                assert a.heading in range(6) and type(a.index) is int
                nxt = view.lattice.step(a.position, view.nominal(a.index))
                assert type(nxt) is tuple and view.lattice.step(list(a.position), view.nominal(a.index)) == nxt
                assert view.lattice.dist(nxt, a.destination) == view.lattice.dist(list(a.position), a.destination) - 1
            assert view.lattice.step((2, 0), 0) is None
            with pytest.raises(AttributeError):
                view.aircraft[0].index = 5
            with pytest.raises(AttributeError):
                view.aircraft = ()
            seen.append([a.index for a in view.aircraft])
            return example.plugin.decide(view)

    check_safety(n=2, resolver=Probe())
    assert len(seen) > 30
    assert all(order == sorted(order) for order in seen)  # canonical priorities: index order
    assert any(order != list(range(len(order))) for order in seen)  # indices survive landings (holds delay some)


def test_nominal_resolver_equals_free_flight():
    """A plug-in that always flies nominal is the implicit resolver with a table that never gives way."""

    class Nominal:
        def decide(self, view):
            return {a.index: view.nominal(a.index) for a in view.aircraft}

    report = check_safety(n=2, resolver=Nominal())
    # Both fly nominal under one non-compliant aircraft at N = 2 (SPEC §10's 432 configurations).
    implicit = check_safety(n=2, noncompliant="any")
    assert report.outcomes["loss_of_separation"] == implicit.robustness["loss_of_separation"] == 432
    assert report.to_dict()["resolver"].startswith("<") and report.to_dict()["resolver"].endswith(".Nominal>")


# -- engines ------------------------------------------------------------------------------------
@pytest.mark.parametrize("engine, words", [
    ("kernel", "the compiled kernel encodes the built-in rule tables"),
    ("smt", "the Z3 encoding encodes the built-in rule tables"),
    ("spin", "the Promela model encodes the built-in rule tables"),
    ("summary", "no vectorised step"),
])
def test_engines_that_encode_rules_refuse(capsys, engine, words):
    line = _main_error(capsys, "--n", "2", "--resolver", EXAMPLE, "--engine", engine)
    assert words in line


def test_auto_picks_explicit_and_says_why(capsys):
    code = check_safety_main(["--no-progress", "--json", "--n", "2", "--resolver", EXAMPLE])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["engine"] == "explicit"
    skipped = {s["engine"]: s["reason"] for s in summary["engine_choice"]["skipped"]}
    assert "plug-in" in skipped["kernel"]


def test_delays_match_the_reference_enumeration():
    from models.disturbance import canonical_witnesses
    from models.state import Scenario

    resolver = load_plugin(EXAMPLE)
    report = check_safety(n=2, resolver=resolver, delays=1, sample=40, seed=1)
    space = report.space
    want = 0
    for i in space.sample_indices(40, 1):
        sc = Scenario.of(space.lattice, space.unrank(i))
        w = canonical_witnesses(sc, resolver.policy(sc), fuel=20, budget=1)
        want += w.loss_of_separation is not None
    assert want > 0
    assert report.robustness["loss_of_separation"] == want


def test_noncompliance_and_margins_and_store(tmp_path):
    nc = check_safety(n=2, resolver=EXAMPLE, noncompliant="any").robustness
    assert nc["loss_of_separation"] == 432  # aircraft 1 never hovers when non-compliant: both fly nominal
    margins = check_safety(n=2, resolver=EXAMPLE, margins=True).to_dict()
    assert margins["min_distance"] is not None
    stored = check_safety(n=2, resolver=EXAMPLE, store=str(tmp_path / "s.sqlite"))
    assert stored.outcomes == check_safety(n=2, resolver=EXAMPLE).outcomes


def test_traces_name_the_plugin_and_replay(tmp_path, capsys, monkeypatch):
    from checkers.cli.check_trace import main as check_trace_main

    folder = tmp_path / "traces"
    report = check_safety(n=2, resolver=EXAMPLE, traces=str(folder))
    assert report.verdict == "violation"
    files = sorted(folder.glob("*.json"))
    assert files
    doc = json.loads(files[0].read_text())
    assert doc["resolver"] == EXAMPLE
    assert any(a and a["move"] == 6 for d in doc["decisions"] for a in d["aircraft"])  # a hold recorded
    monkeypatch.chdir(tmp_path)  # another directory: the absolute path still finds the plug-in
    assert check_trace_main([str(files[0])]) == 0


# -- the other commands ---------------------------------------------------------------------------
def test_check_probability_at_p_zero_is_the_fraction_that_loses_separation(capsys):
    """With p = 0 no aircraft is ever delayed: mean P(LoS) is the perfect world's LoS fraction."""
    from fractions import Fraction

    from checkers.cli.check_probability import main as check_probability_main

    code = check_probability_main(["--no-progress", "--json", "--n", "2", "--resolver", EXAMPLE, "--p-delay", "0",
                                   "--sample", "30", "--seed", "7"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["configurations"] == 30 and summary["decided"] == 30, summary
    records = list(check_safety(n=2, resolver=EXAMPLE, sample=30, seed=7).records())
    los = sum(r["outcome"] == "loss_of_separation" for r in records)
    assert len(records) == 30 and los > 0
    assert summary["p_loss_of_separation"] == pytest.approx(Fraction(los, 30), abs=1e-15)
    assert summary["p_fuel_emergency"] == 0


def test_show_trace_text_explain_and_picture(tmp_path, capsys):
    from checkers.cli.show_trace import main as show_trace_main

    check_safety(n=2, resolver=EXAMPLE, traces=str(tmp_path / "t"), max_traces=1)
    trace = sorted((tmp_path / "t").glob("*.json"))[0]
    assert show_trace_main([str(trace), "--explain"]) == 0
    out = capsys.readouterr().out
    assert "GiveWayByHovering" in out and "LOSS OF SEPARATION" in out
    assert show_trace_main([str(trace), "-o", str(tmp_path / "p.svg")]) == 0
    assert (tmp_path / "p.svg").stat().st_size > 1000
    assert show_trace_main([str(trace), "--html", str(tmp_path / "v.html")]) == 0  # the viewer
    assert "holds at (0,1)" in (tmp_path / "v.html").read_text()


def test_export_scenario_builds_the_plugin_run(tmp_path, capsys):
    """export-scenario (BlueSky's .scn) builds the plug-in's run, its holds flown as hovers
    (SPEC §11: speed 0 on the vertex, then cruise again)."""
    from checkers.cli.export_scenario import main as export_main

    _write(tmp_path, """
        class Nominal:
            def decide(self, view):
                return {a.index: view.nominal(a.index) for a in view.aircraft}
    """)
    out = tmp_path / "c.scn"
    assert export_main(["--n", "2", "--index", "81", "--resolver", f"{tmp_path / 'mine.py'}:Nominal",
                        "-o", str(out)]) == 0
    assert "CRE" in out.read_text()
    capsys.readouterr()
    # configuration 81: the example hovers aircraft 1 in step 1 → 2
    code = export_main(["--n", "2", "--index", "81", "--resolver", EXAMPLE, "-o", str(tmp_path / "h.scn")])
    assert code == 0, capsys.readouterr().err
    assert ">SPD AC1 0\n" in (tmp_path / "h.scn").read_text()


def test_testing_kit_takes_a_plugin():
    from hypothesis import given, settings

    from checkers.testing.exhaustive import violating_indices
    from checkers.testing.properties import assert_moves_are_edges
    from checkers.testing.strategies import reachable_states

    report = violating_indices(EXAMPLE, parse_lattice("hex:2"), 2)
    assert report.count == 66 and report.violations["loss_of_separation"][0] == 81
    checked = []

    @settings(max_examples=10, deadline=None, database=None)
    @given(reachable_states(EXAMPLE, parse_lattice("hex:2"), 3))
    def moves_are_edges(reached):
        scenario, state = reached
        assert_moves_are_edges(EXAMPLE, scenario, state)
        checked.append(state)

    moves_are_edges()
    assert len(checked) == 10


@pytest.mark.slow
def test_compare_resolvers_runs_a_plugin_beside_the_builtins(tmp_path):
    from checkers.cli.compare_resolvers import main as compare_main

    out = tmp_path / "rep"
    code = compare_main(["--n", "2", "-o", str(out), "--no-oracle", "--mip-sample", "0", "--no-variants",
                         "--no-fuel-curve", "--slow-sample", "10", "--no-progress", "--plugin", EXAMPLE])
    assert code in (0, 1)
    index = (out / "index.md").read_text()
    row = next(line for line in index.splitlines() if line.startswith(f"| {EXAMPLE} | 2 |"))
    assert "| 1,050 | 984 | 66 |" in row
    assert list((out / "traces").glob("*GiveWayByHovering-n2/loss_of_separation-00000081.json"))


def test_compare_resolvers_refuses_a_plugin_that_does_not_load(tmp_path, capsys):
    from checkers.cli.compare_resolvers import main as compare_main

    code = compare_main(["--n", "2", "-o", str(tmp_path / "rep"), "--plugin", "nowhere.py:R"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "no file nowhere.py" in err
    assert not (tmp_path / "rep").exists()


@pytest.mark.slow
def test_replay_bluesky_flies_a_plugin(tmp_path, capsys):
    pytest.importorskip("bluesky")
    from checkers.cli.replay_bluesky import main as replay_main

    _write(tmp_path, """
        class Nominal:
            def decide(self, view):
                return {a.index: view.nominal(a.index) for a in view.aircraft}
    """)
    code = replay_main(["--n", "2", "--index", "81", "--resolver", f"{tmp_path / 'mine.py'}:Nominal", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 1 and report["bluesky_los_pairs"] == [[0, 1]]


def test_an_error_on_a_state_only_a_delay_reaches_says_so(plugin_dir, capsys):
    """On hex:2 every plan has length 4, so flying nominal keeps the aircraft's remaining
    distances equal; unequal ones are reached only when someone is delayed (at t = 1 at the earliest)."""
    _write(plugin_dir, """
        class EqualOnly:
            def decide(self, view):
                left = {view.lattice.dist(a.position, a.destination) for a in view.aircraft}
                if len(left) > 1:
                    raise ValueError("unequal remaining distances")
                return {a.index: view.nominal(a.index) for a in view.aircraft}
    """)
    assert check_safety(n=2, resolver="mine.py:EqualOnly").outcomes["loss_of_separation"] == 432
    line = _main_error(capsys, "--n", "2", "--resolver", "mine.py:EqualOnly", "--delays", "1")
    import re

    found = re.search(r"plug-in mine.py:EqualOnly: configuration 0, t = (\d+) under a disturbance, aircraft 0, 1: "
                      r"decide raised ValueError: unequal remaining distances$", line)
    assert found, line
    assert 1 <= int(found.group(1)) <= 3  # the faster aircraft, still airborne, has flown t of its 4 edges


def test_worker_processes_load_the_plugin_again(plugin_dir, capsys):
    """With --workers the campaign layer pickles the resolver: a plug-in travels as its name and
    each worker loads it again; its errors come back as the same one line."""
    from checkers.campaigns.executors import INLINE_BELOW

    k = INLINE_BELOW + 200  # enough to leave this process
    here = check_safety(n=3, resolver=EXAMPLE, sample=k, seed=2)
    there = check_safety(n=3, resolver=EXAMPLE, sample=k, seed=2, workers=2)
    assert there.engine == "simulate" and there.outcomes == here.outcomes and here.configurations == k
    _write(plugin_dir, BAD)
    line = _main_error(capsys, "--n", "3", "--resolver", "mine.py:Raises", "--workers", "2", "--sample", str(k))
    assert line.startswith("check-safety: error: plug-in mine.py:Raises: configuration "), line
    assert "decide raised ZeroDivisionError" in line, line


def test_numpy_integers_are_directions():
    """A plug-in that computes with numpy answers numpy integers: they are directions too."""
    import numpy as np

    class Numpy:
        def decide(self, view):
            moves = {a.index: np.int64(view.nominal(a.index)) for a in view.aircraft}
            assert view.lattice.step(view.aircraft[0].position, np.int8(moves[view.aircraft[0].index])) is not None
            return moves

    assert check_safety(n=2, resolver=Numpy()).outcomes["loss_of_separation"] == 432
