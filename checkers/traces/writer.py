"""The one counterexample writer: per kind up to a limit, re-simulating runs an engine did not keep.

Every command that writes traces goes through here: ``check-safety`` (every engine, and
``--all-priorities``) and ``compare-resolvers``.  A counterexample is a configuration
(with a priority order, canonical by default) and its violation kind; when the engine
did not keep the run, it is re-simulated with the reference simulator (the resolvers are
deterministic, so this is the run the engine classified).  Engines that build their own
documents (a model checker's lasso) hand them over ready.

May import: ``models``, ``resolvers``, :mod:`checkers.traces.format`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from models.disturbance import DisturbedRun
from models.dynamics import Run, simulate
from models.errors import OptionError
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import Configuration
from resolvers.base import Resolver

from checkers.traces.format import disturbance_json, run_to_trace, trace_filename, witness_filename, write_trace

__all__ = ["traces_folder", "counterexample_document", "write_counterexample", "TraceWriter", "witness_runs"]


def traces_folder(path: str | Path | None, *, option: str = "{traces}") -> Path | None:
    """The folder ``path`` (created), ``None`` for none; :class:`OptionError` if it cannot be made."""
    if path is None:
        return None
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"cannot create {option} directory {path}: {exc.strerror}") from None
    return folder


def counterexample_document(
    *,
    lattice: Lattice,
    configuration: Configuration,
    resolver: Resolver,
    resolver_name: str,
    fuel: int,
    min_len: int | None,
    priorities: Sequence[int] | None = None,
    run: Run | DisturbedRun | None = None,
    min_distance: float | None = None,
) -> dict:
    """The ``aam-trace/1`` document of ``configuration`` under ``resolver`` (re-simulated if ``run`` is None).

    ``min_distance``: the min-distance rule the run is checked against (written into the trace).
    """
    if run is None:
        scenario = Scenario.of(lattice, configuration, None if priorities is None else tuple(priorities))
        run = simulate(scenario, resolver.policy(scenario), fuel=fuel, min_distance=min_distance)
    # Decisions (why each move was made) make the trace explain itself: show-trace --explain.
    return run_to_trace(run, resolver=resolver_name, rules=resolver.describe(), min_len=min_len,
                        options=resolver.options(), decisions=resolver)


def write_counterexample(folder: Path, *, kind: str, configuration: Configuration,
                         priorities: Sequence[int] | None = None, **context) -> Path:
    """Write one counterexample into ``folder`` as ``KIND-INDEX[-pORDER].json``; its path.

    ``context``: the keyword arguments of :func:`counterexample_document` but the configuration.
    """
    doc = counterexample_document(configuration=configuration, priorities=priorities, **context)
    prio = None if priorities is None else tuple(priorities)
    return write_trace(folder / trace_filename(kind, configuration.index, prio), doc)


def witness_runs(witnesses: dict[str, list], space, resolver: Resolver, *, fuel: int):
    """``(kind, run, resolver)`` of each witness of ``witnesses`` (per kind, non-robust
    :class:`~models.disturbance.RobustResult`), in ascending configuration order, re-flown
    with :func:`models.disturbance.fly`: the canonical delay (or lost-round, SPEC §13)
    schedule of that kind, or the first aircraft whose non-compliance ends that way; for
    mixed equipage the undisturbed run of the first equipped set that ends that way, with
    that fleet as ``resolver`` (the one its trace names).  ``RuntimeError`` if a witness does not
    end that way (an engine bug, never hidden).  One run per witness."""
    from models.disturbance import fly

    for index, kind, r in sorted((r.index, kind, r) for kind, found in witnesses.items() for r in found):
        scenario = Scenario.of(space.lattice, space.unrank(index))
        if r.by_set is not None:  # mixed equipage (SPEC §13): the first set that ends that way, undisturbed
            fleet = resolver.with_equipped(resolver_sets(r, kind, space.n))
            run = simulate(scenario, fleet.policy(scenario), fuel=fuel)
            if run.outcome != kind:
                raise RuntimeError(f"configuration {index}: the {kind} witness of the engine ends {run.outcome}")
            yield kind, run, fleet
            continue
        if r.lost:  # lost rounds (SPEC §13): the decision depends on who lost the round
            run = fly(scenario, resolver.coordinated(scenario), fuel=fuel, lost=getattr(r.witnesses, kind))
            if run.outcome != kind:
                raise RuntimeError(f"configuration {index}: the {kind} witness of the engine ends {run.outcome}")
            yield kind, run, resolver
            continue
        policy = resolver.disturbed_policy(scenario)  # plan-following for a planner (SPEC §10)
        if r.witnesses is not None:
            run = fly(scenario, policy, fuel=fuel, schedule=getattr(r.witnesses, kind))
        else:
            run = fly(scenario, policy, fuel=fuel, noncompliant=r.noncompliant.index(kind))
        if run.outcome != kind:
            raise RuntimeError(f"configuration {index}: the {kind} witness of the engine ends {run.outcome}")
        yield kind, run, resolver


def resolver_sets(result, kind: str, n: int) -> tuple[int, ...]:
    """The first equipped set (in ``robustness.by_set`` order) whose run ends ``kind``."""
    from resolvers.mixed import equipage_sets

    return equipage_sets(n)[result.by_set.index(kind)]


class TraceWriter:
    """Writes at most ``max_per_kind`` counterexamples of each kind into ``folder``.

    With ``folder=None`` it writes nothing (and :meth:`wants` is always False), so callers
    need no branch for "no ``--traces``".  ``written`` lists the paths, in writing order.
    """

    def __init__(
        self,
        folder: Path | None,
        *,
        lattice: Lattice,
        resolver: Resolver,
        resolver_name: str,
        fuel: int,
        min_len: int | None,
        max_per_kind: int,
        min_distance: float | None = None,
    ) -> None:
        self.folder = folder
        self.max_per_kind = max_per_kind
        self.written: list[str] = []
        self._per_kind: dict[str, int] = {}
        self._context = dict(lattice=lattice, resolver=resolver, resolver_name=resolver_name, fuel=fuel,
                             min_len=min_len, min_distance=min_distance)

    def wants(self, kind: str | None) -> bool:
        """Whether a counterexample of ``kind`` would be written (folder given, limit not reached)."""
        return self.folder is not None and kind is not None and self._per_kind.get(kind, 0) < self.max_per_kind

    def _count(self, kind: str, path: Path) -> Path:
        self._per_kind[kind] = self._per_kind.get(kind, 0) + 1
        self.written.append(str(path))
        return path

    def add(self, kind: str | None, configuration: Configuration, *, priorities: Sequence[int] | None = None,
            run: Run | None = None) -> Path | None:
        """Write the counterexample of ``configuration`` if ``kind`` still wants one; its path or ``None``."""
        if not self.wants(kind):
            return None
        path = write_counterexample(self.folder, kind=kind, configuration=configuration, priorities=priorities,
                                    run=run, **self._context)
        return self._count(kind, path)

    def add_witness(self, kind: str, run, resolver: Resolver | None = None) -> Path | None:
        """Write the witness trace of a :class:`~models.disturbance.DisturbedRun` (SPEC §10) as
        ``KIND-INDEX-delay.json``, ``KIND-INDEX-ncI.json`` or ``KIND-INDEX-lost.json``, or of a
        mixed fleet's run (``resolver``, SPEC §13) as ``KIND-INDEX-eqI_J.json``, if ``kind``
        still wants one."""
        if not self.wants(kind):
            return None
        context = dict(self._context)
        if resolver is not None:
            context.update(resolver=resolver, resolver_name=resolver.name)
        doc = counterexample_document(configuration=run.scenario.configuration, run=run, **context)
        tag = (disturbance_json(run) if isinstance(run, DisturbedRun)
               else {"kind": "equipage", "equipped": list(resolver.options()["equipped"])})
        name = witness_filename(kind, run.scenario.configuration.index, tag)
        return self._count(kind, write_trace(self.folder / name, doc))

    def add_robust(self, witnesses: dict[str, list], space) -> None:
        """Write the witness traces of a disturbance report (``Report.witnesses``, see
        :func:`witness_runs`), in ascending configuration order, up to the limit per kind."""
        if self.folder is None:
            return
        limited = {kind: found[: self.max_per_kind] for kind, found in witnesses.items()}
        for kind, run, resolver in witness_runs(limited, space, self._context["resolver"], fuel=self._context["fuel"]):
            self.add_witness(kind, run, resolver)

    def add_ready(self, kind: str, document: dict, index: int | None = None) -> Path | None:
        """Write a document an engine built itself, if ``kind`` still wants one."""
        if not self.wants(kind):
            return None
        return self._count(kind, write_trace(self.folder / trace_filename(kind, index), document))

    def add_report(self, report, space) -> None:
        """Write the counterexamples of an engine's :class:`~checkers.engines.base.Report`.

        Its violations in ascending configuration index (whatever the kind), then its ready traces.
        """
        if self.folder is None:
            return
        firsts = sorted((int(i), kind) for kind, idx in report.violations.items() for i in idx[: self.max_per_kind])
        for index, kind in firsts:
            self.add(kind, space.unrank(index), run=report.runs.get(index))
        for ready in report.traces:
            self.add_ready(ready.kind, ready.document, ready.index)
