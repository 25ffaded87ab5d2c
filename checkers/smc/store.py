"""``--smc --store``: each chunk's figures committed to the campaign store as it finishes.

The same SQLite file as every ``--store`` (:class:`~checkers.campaigns.store.ResultStore`):
a chunk is a row of its ``chunks`` table, its figures (:func:`checkers.smc.run.chunk_figures`)
as the row's tally, its digest naming the SMC job (every parameter, the seed and the chunk
size) and the chunk number.  A rerun with the same options reads the stored chunks back
instead of flying them again, so a killed run resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import json

from checkers.campaigns.jobs import Job
from checkers.campaigns.store import ResultStore

__all__ = ["SmcStore"]


class SmcStore:
    """The chunks of one SMC job in a campaign store."""

    def __init__(self, path, job) -> None:
        from models.lattice import Lattice

        self._store = ResultStore(path)
        # A campaign of its own (resolver "smc:NAME"): never mixed with an exhaustive run's chunks.
        self._job = Job.of(lattice=Lattice(job.lattice_spec, job.vertices), n=job.n, min_len=job.min_len,
                           fuel=job.fuel, resolver_name=f"smc:{job.resolver.name}", resolver=job.resolver,
                           disturbance=job.disturbance)
        text = json.dumps(job.describe(), sort_keys=True, separators=(",", ":"))
        self._prefix = "smc:" + hashlib.sha256(text.encode()).hexdigest()[:32]
        self._known = {digest: fields["smc"] for digest, (_, fields) in self._store.tallies(self._job).items()
                       if digest.startswith(self._prefix + ":")}

    def _digest(self, chunk: int) -> str:
        return f"{self._prefix}:{chunk}"

    def get(self, chunk: int) -> dict | None:
        """The stored figures of ``chunk``, or ``None``."""
        return self._known.get(self._digest(chunk))

    def put(self, chunk: int, figures: dict) -> None:
        """Commit ``chunk``'s figures (one transaction); only a whole chunk (a run's last may be cut short)."""
        from checkers.smc.sampler import CHUNK

        if figures["size"] != CHUNK or self._digest(chunk) in self._known:
            return
        self._store.add_tally(self._job, digest=self._digest(chunk), lo=chunk, hi=chunk, count=figures["size"],
                              tally={"smc": figures, "flown_by_dist": {}}, violations={}, seconds=figures["tally"]["compute_seconds"], session=None)
        self._known[self._digest(chunk)] = figures

    def close(self) -> None:
        self._store.close()
