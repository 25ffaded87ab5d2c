"""export_model: the implicit rules' transition system for another model checker (SPIN's Promela, PRISM)."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

from models.errors import OptionError

from checkers.api._common import CommandReport, _html_table, _lattice, _refusing_unknown_options, _whole
from checkers.explore.spin.promela import LIVELOCK_MACRO

__all__ = ["FORMATS", "LIVELOCK_MACRO", "ExportReport", "export_model"]

#: The model languages ``export_model`` writes.
FORMATS = ("promela", "prism")


@dataclass(frozen=True)
class ExportReport(CommandReport):
    """A model written for another model checker (``export-model``).

    ``model`` is its text; ``output`` the file it was written to (``None``: not written).
    ``configurations`` is how many configurations the initial choice ranges over (one for
    PRISM), ``states`` the PRISM chain's states (``None`` for Promela), ``lines`` the
    model's line count: the figures the command prints.
    """

    format: str
    n: int
    lattice: str
    resolver: str
    index: int | None
    configurations: int
    states: int | None
    lines: int
    p_delay: str | None
    parametric: bool
    output: str | None
    model: str

    def to_dict(self) -> dict[str, Any]:
        """``export-model --json``: the figures, and the model itself when it was not written to a file."""
        return {"format": self.format, "n": self.n, "lattice": self.lattice, "resolver": self.resolver,
                "index": self.index, "configurations": self.configurations, "states": self.states, "lines": self.lines,
                "p_delay": self.p_delay, "parametric": self.parametric, "output": self.output,
                "model": None if self.output is not None else self.model}

    def _repr_html_(self) -> str:  # the figures, not the model's text
        rows: list[tuple[str, object]] = [(k, v) for k, v in self.to_dict().items() if k != "model"]
        return _html_table(rows, caption=f"export_model: {self.format}")

    def summary(self) -> str:
        """The line the command prints on stderr after writing the file."""
        if self.format == "prism":
            return f"wrote {self.output} (configuration {self.index}, {self.states:,} states, {self.lines:,} lines)"
        return (f"wrote {self.output} ({self.configurations:,} configuration{'s' if self.configurations != 1 else ''}, "
                f"{self.lines:,} lines)")


def _probability_text(value: Any, name: str) -> str | None:
    """A probability as the exact text :func:`parse_probability` reads (``0.05``, ``1/20``)."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, Fraction)):
        raise OptionError(f"{{{name}}} must be a probability (0.05, '1/20' or a Fraction), not {type(value).__name__}")
    return repr(value) if isinstance(value, float) else str(value)


def _prism_model(*, lattice: Any, n: int, rules: Any, fuel: int, min_len: int, index: int | None, p_delay: Any,
                 parametric: bool, resolver: str | None, p_lost: Any, equipped: Any, command: str) -> dict[str, Any]:
    """``format="prism"``: one configuration's DTMC (:mod:`checkers.probability.prism`), as report fields."""
    from models.errors import ConfigurationError
    from models.state import Scenario
    from models.traffic import ConfigurationSpace

    from checkers.api.probability import fleet_resolver
    from checkers.probability.base import parse_probability
    from checkers.probability.chain import compiled_chain, compiled_refusal, reference_chain
    from checkers.probability.prism import prism_model

    delay_text, lost_text = _probability_text(p_delay, "p_delay"), _probability_text(p_lost, "p_lost")
    if lost_text is not None:  # SPEC §13: the probability is the loss probability
        if delay_text is not None or parametric:
            raise OptionError("{p_lost} is the model's one probability: no {p_delay} or {parametric} with it")
    if parametric and delay_text is not None:
        raise OptionError("{parametric} leaves p undefined: it takes no {p_delay}")
    text = lost_text if lost_text is not None else delay_text
    if text is None and not parametric:
        raise OptionError("{format} prism needs {p_delay} P (the delay probability, e.g. 0.05 or 1/20) or {parametric}")
    if index is None:
        raise OptionError("{format} prism writes one configuration: give {index} I")
    p = None if text is None else parse_probability(text, option="{p_lost}" if lost_text is not None else "{p_delay}")
    lat = _lattice(lattice)
    space = ConfigurationSpace(lat, n, min_len=min_len)
    if index >= len(space):
        raise ConfigurationError(f"{{index:{index}}}: N={n} has {len(space):,} configurations (0..{len(space) - 1})")
    name = resolver or "implicit"
    fleet = fleet_resolver(n=space.n, resolver=name, rules=rules, fuel=fuel, equipped=equipped, lost=lost_text is not None)
    scenario = Scenario.of(lat, space.unrank(index))
    if lost_text is not None:
        chain = reference_chain(scenario, fleet.coordinated(scenario), fuel=fuel)
    elif compiled_refusal(fleet, lat, n) is None:
        chain = compiled_chain(scenario, fleet, fuel=fuel)
    else:
        chain = reference_chain(scenario, fleet.disturbed_policy(scenario), fuel=fuel)
    model = prism_model(chain, p, lattice=lat, index=index, resolver_name=name, command=command)
    return {"lattice": lat.spec, "resolver": name, "configurations": 1, "states": chain.states + 3, "p_delay": text,
            "model": model}


@_refusing_unknown_options
def export_model(*, format: str, n: int, lattice: Any = "hex:2", rules: Any = None, fuel: int = 20, min_len: int = 4,
                 index: int | None = None, p_delay: Any = None, parametric: bool = False, resolver: str | None = None,
                 p_lost: Any = None, equipped: Any = None, output: str | Path | None = None,
                 command: str | None = None) -> ExportReport:
    """The transition system of ``n`` aircraft for another model checker: ``export-model``.

    Parameters
    ----------
    format : {"promela", "prism"}
        ``"promela"``: one SPIN model of the implicit rules (every configuration, or
        ``index``).  ``"prism"``: one configuration's DTMC under random delays (SPEC §10).
    n : int
        Number of aircraft.
    lattice, rules, fuel, min_len
        As every command takes them (``"hex:2"``, the paper's rules, 20, 4).
    index : int, optional
        Only configuration ``index`` (canonical, SPEC §2); required by ``"prism"``.
    p_delay : str, Fraction or float, optional
        ``"prism"``: the delay probability (``"1/20"``, ``0.05``), exact.
    parametric : bool
        ``"prism"``: ``p`` an undefined constant (a parametric DTMC); not with ``p_delay``.
    resolver : str, optional
        ``"prism"``: the conflict resolver (default implicit).
    p_lost : str, Fraction or float, optional
        ``"prism"``, instead of ``p_delay`` (SPEC §13): the probability that an equipped
        aircraft loses its coordination round.
    equipped : list of int, optional
        ``"prism"``: a mixed fleet (SPEC §13), these aircraft negotiate.
    output : str or Path, optional
        Write the model here, whole or not at all (a failing call changes no file).
    command : str, optional
        How the model was made, written into its header (the command writes its command line).

    Returns
    -------
    ExportReport
        ``to_dict()`` is the command's ``--json``; ``model`` the text.

    Raises
    ------
    OptionError
        An unknown format, options of the other format, a missing or malformed
        probability, an output that cannot be written or is one of the inputs.
    ConfigurationError
        ``index`` out of range.
    RulesError, LatticeError, ResolverError
        A bad rules file, lattice or resolver.

    Examples
    --------
    >>> from checkers import export_model
    >>> report = export_model(format="prism", n=2, lattice="para:2x2", min_len=1, index=0, p_delay="1/20")
    >>> report.configurations, report.model.startswith("//")
    (1, True)
    """
    from checkers.atomic import check_distinct, check_output_file, write_text

    if format not in FORMATS:
        raise OptionError(f"{{format}} {format!r}: give one of {', '.join(FORMATS)}")
    n, fuel, min_len = _whole(n, "n", 1), _whole(fuel, "fuel", 1), _whole(min_len, "min_len", 1)
    if index is not None:
        index = _whole(index, "index", 0)
    if output is not None:  # refused before the model is built, and never over an input
        check_output_file(output, option="{output}")
        check_distinct(outputs={"{output}": output},
                       inputs={"{rules}": rules, "{lattice}": lattice if isinstance(lattice, (str, Path)) else None})
    made = command if command is not None else f"checkers.export_model(format={format!r}, n={n}, ...)"
    if format == "prism":
        fields = _prism_model(lattice=lattice, n=n, rules=rules, fuel=fuel, min_len=min_len, index=index, p_delay=p_delay,
                              parametric=parametric, resolver=resolver, p_lost=p_lost, equipped=equipped, command=made)
    else:
        if p_delay is not None or resolver is not None or parametric or p_lost is not None or equipped is not None:
            raise OptionError("{p_delay}, {p_lost}, {equipped}, {parametric} and {resolver} are for {format} prism (the "
                              "Promela model is the implicit rules')")
        from resolvers.rules import load_rules

        from checkers.explore.spin.promela import promela_model

        lat = _lattice(lattice)
        promela = promela_model(lattice=lat, n=n, rules=load_rules(rules), fuel=fuel, min_len=min_len,
                                indices=None if index is None else [index], command=made)
        fields = {"lattice": lat.spec, "resolver": "implicit", "configurations": promela.configurations, "states": None,
                  "p_delay": None, "model": promela.text}
    if output is not None:
        write_text(output, fields["model"], option="{output}")  # whole or not at all
    return ExportReport(format=format, n=n, index=index, parametric=bool(parametric),
                        lines=fields["model"].count("\n"), output=None if output is None else str(output), **fields)
