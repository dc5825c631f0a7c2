"""ROS domain IDs (and CPU cores) handed out so that concurrent runs never meet.

Each domain is claimed with an exclusive, non-blocking ``flock`` on a file in the
temporary folder; the claim lasts as long as the returned handle is open (it ends by
itself when the process dies).  IDs come from 1-101, the range ROS 2 documents as
safe on Linux (higher IDs can collide with ephemeral UDP ports).
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path
from typing import IO

SAFE_DOMAINS = range(1, 102)


class NoFreeDomainError(RuntimeError):
    """Every domain of the range is claimed by another process."""


class DomainClaim:
    """A claimed ROS domain ID; :meth:`release` (or process exit) frees it."""

    def __init__(self, domain: int, handle: IO[str]) -> None:
        self.domain = domain
        self._handle: IO[str] | None = handle

    def release(self) -> None:
        """Free the domain (idempotent)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _lock_dir() -> Path:
    d = Path(tempfile.gettempdir()) / "slipctl-ros-domains"
    d.mkdir(exist_ok=True)
    return d


def _claim(kind: str, ids: list[int]) -> DomainClaim | None:
    """Claim the first of ``ids`` no other process holds (``KIND-ID.lock`` flocks)."""
    folder = _lock_dir()
    for i in ids:
        handle = open(folder / f"{kind}-{i}.lock", "w")  # noqa: SIM115 (held open)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        return DomainClaim(i, handle)
    return None


#: The environment variable that narrows the domains runs claim (:func:`allowed_domains`).
DOMAINS_ENV = "SLIPCTL_DOMAINS"


class DomainsSettingError(ValueError):
    """``SLIPCTL_DOMAINS`` is not a domain or a range ``A-B`` inside 1-101."""

    def __init__(self, value: str) -> None:
        super().__init__(f"{DOMAINS_ENV}={value!r}: give a ROS domain or a range A-B "
                         f"inside {SAFE_DOMAINS[0]}-{SAFE_DOMAINS[-1]}, e.g. 32 or 40-49")
        self.value = value


def allowed_domains() -> range:
    """The domains runs claim: ``SLIPCTL_DOMAINS`` (``N`` or ``A-B``) when set, else
    1-101.  A claim keeps runs from each other, not from a program started without one
    (``ros2 run`` in a shell's ROS_DOMAIN_ID); on a machine shared by several users
    give each a range of their own.  Raises DomainsSettingError for a bad value."""
    value = os.environ.get(DOMAINS_ENV, "").strip()
    if not value:
        return SAFE_DOMAINS
    lo, dash, hi = value.partition("-")
    if not (lo.isdigit() and (hi.isdigit() or not dash)):
        raise DomainsSettingError(value)
    domains = range(int(lo), int(hi or lo) + 1)
    if not domains or domains[0] < SAFE_DOMAINS[0] or domains[-1] > SAFE_DOMAINS[-1]:
        raise DomainsSettingError(value)
    return domains


def claim_domain(domains: range | None = None, seed: int | None = None) -> DomainClaim:
    """Claim a free domain of ``domains`` (None: :func:`allowed_domains`), trying them
    from a random start.

    Raises NoFreeDomainError when all are taken.
    """
    ids = list(allowed_domains() if domains is None else domains)
    start = random.Random(seed if seed is not None else os.getpid()).randrange(len(ids))
    claim = _claim("domain", ids[start:] + ids[:start])
    if claim is None:
        raise NoFreeDomainError(f"all ROS domains {ids[0]}..{ids[-1]} are claimed")
    return claim


def pin_to_free_cpu() -> DomainClaim | None:
    """Pin this process to a core no other claimant holds, and hold the claim.

    A lockstep run is one busy thread plus DDS and bag-writer threads; on a core of
    its own it runs 10-15 % faster than when the scheduler moves it and its threads
    between cores (cross-core hand-offs, docs/BENCHMARKS.md), and two runs side by side
    on a 2-core machine each get one.  Claims use the flock folder of the domains
    (``cpu-K.lock``); returns None (no pinning) when every allowed core is claimed or
    the platform cannot pin.  The claim lasts while the returned handle is open.
    """
    if not hasattr(os, "sched_setaffinity"):
        return None
    claim = _claim("cpu", sorted(os.sched_getaffinity(0)))
    if claim is not None:
        os.sched_setaffinity(0, {claim.domain})
    return claim
