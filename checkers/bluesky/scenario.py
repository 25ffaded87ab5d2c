"""A trace as a BlueSky scenario: the lattice on a local tangent plane, one flight per aircraft.

Pure Python (BlueSky is not imported here), so ``export-scenario`` works without it.

Placement (docs/margins.md):

* The lattice's planar embedding (SPEC §1, ``x = q + r/2``, ``y = r·√3/2`` edge lengths)
  is scaled by ``spacing`` metres and laid on the plane tangent to the Earth at the
  reference point :data:`REFERENCE` (TU Delft, 52.0000° N, 4.3700° E, where BlueSky is
  made), ``x`` east and ``y`` north.  Metres become degrees by the local equirectangular
  map (``Δlat = y / R``, ``Δlon = x / (R·cos lat₀)``, ``R`` = 6,371,000 m): over the few
  kilometres of a lattice its distortion is below a millimetre per kilometre squared,
  far below BlueSky's own turn dynamics.  :func:`to_plane` is the inverse used to measure
  BlueSky's positions.
* Every aircraft is a Eurocopter EC135 (``EC35``, BlueSky's OpenAP rotorcraft: it can fly
  slowly, up to 72 m/s), created at its vertex at ``t = 0`` heading along its first edge,
  at :data:`ALTITUDE_FT` (500 ft), with one waypoint per vertex it reaches (``ADDWPT``) and
  deleted (``DEL``) when it lands, or when the trace ends (its violation).
* A hold (SPEC §11) is a hover: the aircraft's speed is set to 0 (``SPD … 0``) when it
  reaches the vertex it holds on and back to the cruise speed when the hold ends.  BlueSky
  flies the change with the EC135's acceleration, so the hover is approximate: the aircraft
  slows down past its vertex and comes back to it (the replay measures the difference).
* Speed: one edge per step is a ground speed of ``spacing / step_seconds``.  With no wind
  that is the true airspeed; BlueSky's commands take calibrated airspeed in knots, so the
  exported CAS is the TAS converted at the flight altitude in the ISA atmosphere
  (:func:`cas_from_tas`; at 500 ft the CAS is 0.7 % below the TAS).
* Conflict detection on (``ASAS ON``, BlueSky's state-based detection), protected zone
  radius ``pz`` metres (``ZONER``, in nautical miles), look-ahead one step (``DTLOOK``),
  resolution off (``RESO OFF``): our rules already decided the paths.

Complexity: :math:`O(T·N)` lines for ``N`` aircraft over ``T`` steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from models.errors import OptionError, TraceError
from models.geometry import cartesian, pair_min_sq
from models.lattice import Lattice

__all__ = ["REFERENCE", "ALTITUDE_FT", "ACTYPE", "NM", "Placement", "Flight", "flights_of", "scenario_lines",
           "write_scenario_text", "lattice_distances", "cas_from_tas", "to_plane", "to_latlon", "callsign"]

#: The reference point of the tangent plane: TU Delft (latitude, longitude in degrees).
REFERENCE = (52.0, 4.37)
#: Flight altitude: low, so that calibrated and true airspeed nearly agree.
ALTITUDE_FT = 500.0
#: BlueSky aircraft type: OpenAP's EC135 helicopter (slow flight allowed).
ACTYPE = "EC35"
#: Its maximum speed in OpenAP (m/s), less a margin: faster lattices are refused.
MAX_SPEED = 70.0
NM = 1852.0
EARTH_RADIUS = 6_371_000.0
_FT = 0.3048
_KT = NM / 3600.0


@dataclass(frozen=True)
class Placement:
    """How the lattice is flown: edge length (m), step duration (s), protected zone radius (m)."""

    spacing: float = 1000.0
    step_seconds: float = 60.0
    pz: float = 200.0
    reference: tuple[float, float] = REFERENCE

    def __post_init__(self) -> None:
        for name in ("spacing", "step_seconds", "pz"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise OptionError(f"{{{name}}} must be a positive number, got {value!r}")
        if self.pz >= self.spacing:
            raise OptionError(f"{{pz:{self.pz:g}}} m must be smaller than the lattice spacing {self.spacing:g} m: "
                              "aircraft on neighbouring vertices would be in loss of separation")
        if self.speed > MAX_SPEED:
            raise OptionError(f"one edge of {self.spacing:g} m per {self.step_seconds:g} s is {self.speed:.1f} m/s: "
                              f"faster than BlueSky's {ACTYPE} flies ({MAX_SPEED:g} m/s); lengthen {{step_seconds}}")

    @property
    def speed(self) -> float:
        """Ground speed (m/s) that flies one edge per step."""
        return self.spacing / self.step_seconds


@dataclass(frozen=True)
class Flight:
    """One aircraft's path: the vertices at ``t = 0, 1, …`` and when it leaves the scenario.

    ``landed`` says whether it lands at the end of ``vertices`` (else it is still airborne
    when the trace ends).
    """

    aircraft: int
    vertices: tuple[int, ...]
    landed: bool

    @property
    def end(self) -> int:
        return len(self.vertices) - 1


def callsign(k: int) -> str:
    """BlueSky's id of aircraft ``k``."""
    return f"AC{k}"


def flights_of(lattice: Lattice, steps: Sequence[dict], destinations: Sequence[int], *,
               hovers: bool = False) -> list[Flight]:
    """Each aircraft's vertices from a trace's ``steps``; :class:`TraceError` if BlueSky cannot fly them.

    A step that jumps further than one edge is refused; so is one that keeps an aircraft on
    its vertex (a delay), unless ``hovers`` (a trace of a resolver that holds, SPEC §11:
    the stay is a hold, flown as a hover).
    """
    n = len(steps[0]["positions"])
    out = []
    for k in range(n):
        path: list[int] = []
        for step in steps:
            p = step["positions"][k]
            if p is None:
                break
            path.append(lattice.vertex(*p))
        if not path:
            raise TraceError(f"aircraft {k} is not airborne at t = 0: BlueSky flies a trace from its start")
        for t, (a, b) in enumerate(zip(path, path[1:])):
            if a == b and not hovers:
                raise TraceError(f"aircraft {k} stays on {list(lattice.coords[a])} in step {t} → {t + 1} (a delay): "
                                 "the BlueSky scenario flies one edge per step at constant speed, with no hover")
            if a != b and lattice.dist(a, b) != 1:
                raise TraceError(f"aircraft {k} moves from {list(lattice.coords[a])} to {list(lattice.coords[b])} in "
                                 f"step {t} → {t + 1}: not one edge")
        out.append(Flight(k, tuple(path), path[-1] == destinations[k] and len(path) > 1))
    return out


def lattice_distances(lattice: Lattice, flights: Sequence[Flight]) -> dict[tuple[int, int], tuple[float, int]]:
    """Per pair airborne together: our closed-form ``(min distance in edges, step t of it)``.

    The minimum over the steps ``t → t+1`` both fly (:mod:`models.geometry`).
    """
    co = lattice.coords
    out = {}
    for a in range(len(flights)):
        for b in range(a + 1, len(flights)):
            fa, fb = flights[a], flights[b]
            best = None
            for t in range(min(fa.end, fb.end)):
                d2 = pair_min_sq(co[fa.vertices[t]], co[fa.vertices[t + 1]], co[fb.vertices[t]], co[fb.vertices[t + 1]])
                if best is None or d2 < best[0]:
                    best = (d2, t)
            if best is not None:
                out[(a, b)] = (math.sqrt(float(best[0])), best[1])
    return out


def to_latlon(east: float, north: float, reference: tuple[float, float] = REFERENCE) -> tuple[float, float]:
    """Tangent-plane metres to degrees (the local equirectangular map)."""
    lat0, lon0 = reference
    return (lat0 + math.degrees(north / EARTH_RADIUS),
            lon0 + math.degrees(east / (EARTH_RADIUS * math.cos(math.radians(lat0)))))


def to_plane(lat: float, lon: float, reference: tuple[float, float] = REFERENCE) -> tuple[float, float]:
    """Degrees to tangent-plane metres (east, north): the inverse of :func:`to_latlon`."""
    lat0, lon0 = reference
    return (math.radians(lon - lon0) * EARTH_RADIUS * math.cos(math.radians(lat0)),
            math.radians(lat - lat0) * EARTH_RADIUS)


def _vertex_latlon(lattice: Lattice, v: int, placement: Placement) -> tuple[float, float]:
    x, y = cartesian(*lattice.coords[v])
    return to_latlon(x * placement.spacing, y * placement.spacing, placement.reference)


def cas_from_tas(tas: float, altitude_m: float) -> float:
    """Calibrated airspeed (m/s) of true airspeed ``tas`` at ``altitude_m`` in the ISA troposphere.

    Compressible (Saint-Venant) relation through the impact pressure, as BlueSky's
    ``vtas2cas``: ``qc = p·((1 + ρ·v²/(7p))^3.5 − 1)``, ``cas = √(7p₀/ρ₀·((qc/p₀ + 1)^(1/3.5) − 1))``.
    """
    t0, p0, rho0, lapse, g, r = 288.15, 101325.0, 1.225, -0.0065, 9.80665, 287.05287
    temp = t0 + lapse * altitude_m
    p = p0 * (temp / t0) ** (-g / (lapse * r))
    rho = p / (r * temp)
    qc = p * ((1 + rho * tas * tas / (7 * p)) ** 3.5 - 1)
    return math.sqrt(7 * p0 / rho0 * ((qc / p0 + 1) ** (1 / 3.5) - 1))


def _stamp(seconds: float) -> str:
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{int(h):02d}:{int(m):02d}:{s:05.2f}"


def _hovers(vertices: Sequence[int]) -> list[tuple[int, int]]:
    """The ``(first step, last step + 1)`` of each run of holds in ``vertices`` (SPEC §11)."""
    out: list[tuple[int, int]] = []
    for t, (a, b) in enumerate(zip(vertices, vertices[1:])):
        if a == b:
            if out and out[-1][1] == t:
                out[-1] = (out[-1][0], t + 1)
            else:
                out.append((t, t + 1))
    return out


def _heading(lattice: Lattice, a: int, b: int) -> float:
    """BlueSky heading (degrees clockwise from North) of edge ``a → b``."""
    return (90.0 - 60.0 * lattice.direction(a, b)) % 360.0


def scenario_lines(lattice: Lattice, flights: Sequence[Flight], placement: Placement, *,
                   title: str = "") -> list[tuple[float, str]]:
    """The scenario as ``(time in seconds, command)`` pairs, in time order (stable)."""
    cas_kt = cas_from_tas(placement.speed, ALTITUDE_FT * _FT) / _KT
    out: list[tuple[float, str]] = [
        (0.0, "ASAS ON"),  # select detection before setting its zone: selecting resets it
        (0.0, f"ZONER {placement.pz / NM:.6f}"),
        (0.0, "ZONEDH 1000"),
        (0.0, f"DTLOOK {placement.step_seconds:g}"),
        (0.0, "RESO OFF"),
    ]
    for v, (q, r) in enumerate(lattice.coords):  # the lattice, as named waypoints (for BlueSky's display)
        lat, lon = _vertex_latlon(lattice, v, placement)
        out.append((0.0, f"DEFWPT {_vertex_name(q, r)} {lat:.7f} {lon:.7f}"))
    end = max((f.end for f in flights), default=0)
    for f in flights:
        acid = callsign(f.aircraft)
        lat, lon = _vertex_latlon(lattice, f.vertices[0], placement)
        moving = [v for v in f.vertices[1:] if v != f.vertices[0]]
        heading = _heading(lattice, f.vertices[0], moving[0]) if moving else 0.0
        hovers = _hovers(f.vertices)
        start = 0.0 if hovers and hovers[0][0] == 0 else cas_kt  # a hold at t = 0 starts still
        out.append((0.0, f"CRE {acid} {ACTYPE} {lat:.7f} {lon:.7f} {heading:.1f} {ALTITUDE_FT:.0f} {start:.3f}"))
        for t1, t2 in hovers:  # SPEC §11: a hold is a hover on the vertex
            if t1 > 0:
                out.append((t1 * placement.step_seconds, f"SPD {acid} 0"))
            out.append((t2 * placement.step_seconds, f"SPD {acid} {cas_kt:.3f}"))
        for prev, v in zip(f.vertices, f.vertices[1:]):
            if v == prev:
                continue  # the hovered vertex is already a waypoint
            lat, lon = _vertex_latlon(lattice, v, placement)
            out.append((0.0, f"ADDWPT {acid} {lat:.7f} {lon:.7f} {ALTITUDE_FT:.0f} {cas_kt:.3f}"))
        out.append((0.0, f"LNAV {acid} ON"))
        # Leaves the airspace when it lands (SPEC §3) or when the trace ends.
        out.append((f.end * placement.step_seconds if f.landed else end * placement.step_seconds, f"DEL {acid}"))
    out.sort(key=lambda x: x[0])
    return out


def _vertex_name(q: int, r: int) -> str:
    def part(x: int) -> str:
        return ("P" if x >= 0 else "M") + str(abs(x))

    return f"V{part(q)}{part(r)}"


def write_scenario_text(lines: Sequence[tuple[float, str]], *, header: Sequence[str] = ()) -> str:
    """The ``.scn`` text: comment lines, then ``HH:MM:SS.ss>COMMAND`` lines."""
    out = [f"# {h}" if h else "#" for h in header]
    out += [f"{_stamp(t)}>{cmd}" for t, cmd in lines]
    return "\n".join(out) + "\n"
