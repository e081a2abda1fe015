"""What Alg. 1 can keep from its last run when the master replans.

A master replan usually changes the plan from one action on: the samples before
it are the same, so the slider's motion over them is too. Alg. 1 records its
loop state before every sample (:class:`Marks`); the next run with the same
slider grasp starts from the latest state whose inputs have not changed.

The state before sample k depends on the samples before k, on the ``lookahead``
samples after each of them (a candidate must still pass there) and, before a
tension hold window, on the samples of that window (the free hand must be able
to grab the cable all through it). :func:`digests` gives each sample a rolling
digest of its content and of all samples before it, and the index of the last
sample the state before it depends on; two runs agree on the state before k when
both the index and the digest there agree.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tamp_tether.task.trajectory import Sample


@dataclass(frozen=True)
class Digests:
    """Attributes:
    rolling: Per sample, the digest of it and all samples before it (their content
        and whether the cable is held there).
    depends: Per sample k, the index of the last sample the state before k depends
        on (-1: none).
    """

    rolling: tuple[bytes, ...]
    depends: tuple[int, ...]

    def key(self, k: int, upto: int = -1) -> tuple:
        """What the state before sample k depends on, as a comparable value; ``upto``:
        a later sample it depends on too (a bridge chosen for a dead end there)."""
        e = max(self.depends[k], upto)
        if e >= len(self.rolling):
            return (self.depends[k], None, False)
        return (self.depends[k], self.rolling[e] if e >= 0 else b"", e == len(self.rolling) - 1)

    def first_difference(self, other: Digests) -> int:
        """The first sample index at which the two sample lists differ."""
        n = min(len(self.rolling), len(other.rolling))
        lo, hi = 0, n  # rolling digests agree on a prefix: bisect its end
        while lo < hi:
            mid = (lo + hi) // 2
            if self.rolling[mid] == other.rolling[mid]:
                lo = mid + 1
            else:
                hi = mid
        return lo


def digests(samples: Sequence[Sample], frozen: Sequence[bool], lookahead: int,
            q_start: NDArray[np.float64] | None = None) -> Digests:
    """The rolling digests and dependency ends of a run's inputs (``q_start``: the
    configuration the run starts from, part of every digest)."""
    n = len(samples)
    rolling: list[bytes] = []
    h = b"" if q_start is None else hashlib.blake2b(
        np.asarray(q_start, float).tobytes(), digest_size=16).digest()
    for s, f in zip(samples, frozen, strict=True):
        m = hashlib.blake2b(h, digest_size=16)
        m.update(np.asarray(s.q, float).tobytes())
        m.update(np.asarray(s.T_world_tool, float).tobytes())
        m.update(f"{s.index}|{s.action}|{s.segment}|{s.kind}|{sorted(s.holders)}|{f}".encode())
        h = m.digest()
        rolling.append(h)
    # end of the held run that starts at each sample (the window a hold test looks at)
    run_end = [-1] * n
    end = -1
    for k in range(n - 1, -1, -1):
        if frozen[k]:
            end = k if end < 0 else end
        else:
            end = -1
        run_end[k] = end
    depends = [-1] * n
    dep = -1
    for k in range(1, n):
        j = k - 1  # processing sample j looks at j + lookahead and the window after j
        dep = max(dep, min(j + lookahead, n - 1), j)
        if frozen[k]:
            dep = max(dep, run_end[k])
        depends[k] = dep
    return Digests(tuple(rolling), tuple(depends))


@dataclass
class Marks:
    """One run of Alg. 1 with one slider grasp: its inputs' digests, its steps and its
    loop state before each sample it reached (steps so far, assistant configuration,
    slider point, last candidate). ``failed_at``: the sample where it got stuck
    (None: it went through); ``why``: the reason; ``fail_upto``: the last sample
    that dead end depends on; ``restarts``: how many times the
    grasp's runs were started again afresh from a random first pose. ``upto``: per
    state chosen by a bridge (the slider moved back before a dead end), the last
    sample that choice depends on (what made the run stuck there), beyond the
    digests' own dependency."""

    digests: Digests
    steps: list = field(default_factory=list)
    states: list[tuple[int, NDArray[np.float64], NDArray[np.float64] | None, int]] = \
        field(default_factory=list)
    failed_at: int | None = None
    why: str = ""
    #: the last sample the dead end at ``failed_at`` depends on
    fail_upto: int = -1
    restarts: int = 0
    upto: dict[int, int] = field(default_factory=dict)

    def resume_point(self, new: Digests) -> int:
        """The latest sample before which the new run's state is this run's (0: none)."""
        k = min(len(self.states), len(new.depends)) - 1
        while k > 0 and self.digests.key(k, self.upto.get(k, -1)) != new.key(
                k, self.upto.get(k, -1)):
            k -= 1
        return max(k, 0)
