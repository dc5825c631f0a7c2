"""Domain claims exclude each other, across processes too."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from slipctl.domains import (
    DomainsSettingError,
    NoFreeDomainError,
    allowed_domains,
    claim_domain,
)


def test_claims_are_exclusive_and_released() -> None:
    with claim_domain(range(150, 153)) as a, claim_domain(range(150, 153)) as b:
        assert a.domain != b.domain
        c = claim_domain(range(150, 153))
        with pytest.raises(NoFreeDomainError, match=r"150\.\.152"):
            claim_domain(range(150, 153))
        c.release()
    # all three free again
    claims = [claim_domain(range(150, 153)) for _ in range(3)]
    assert sorted(x.domain for x in claims) == [150, 151, 152]
    for x in claims:
        x.release()


def test_this_test_process_holds_its_domain() -> None:
    # test/conftest.py claimed ROS_DOMAIN_ID for this process (for each pytest-xdist
    # worker its own): the claim is held for the whole session, so no other claimant
    # (another worker, a run of the experiment engine) can take the same domain
    domain = int(os.environ["ROS_DOMAIN_ID"])
    assert domain in range(1, 102)
    with pytest.raises(NoFreeDomainError):
        claim_domain(range(domain, domain + 1))


def test_another_process_sees_the_claim() -> None:
    with claim_domain(range(160, 161)):
        code = ("from slipctl.domains import claim_domain, NoFreeDomainError\n"
                "try:\n    claim_domain(range(160, 161))\nexcept NoFreeDomainError:\n"
                "    raise SystemExit(3)\n")
        result = subprocess.run([sys.executable, "-c", code], check=False, timeout=60)
        assert result.returncode == 3


def test_runs_pin_to_cores_no_other_run_holds() -> None:
    import os
    import subprocess
    import sys

    cores = sorted(os.sched_getaffinity(0))
    code = ("import os, sys, time\nfrom slipctl.domains import pin_to_free_cpu\n"
            "c = pin_to_free_cpu()\nprint(-1 if c is None else c.domain, "
            "sorted(os.sched_getaffinity(0)), flush=True)\ntime.sleep(3)\n")
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              text=True) for _ in range(len(cores) + 1)]
    lines = [p.stdout.readline().split(" ", 1) for p in procs if p.stdout is not None]
    for p in procs:
        p.kill()
        p.wait()
    got = [int(core) for core, _ in lines]
    pinned = [c for c in got if c >= 0]
    # each core to one run at most, every pinned run on exactly its core, and the run
    # that found all cores claimed runs unpinned (other claimants may hold some too)
    assert len(pinned) == len(set(pinned)) and -1 in got
    for (_, affinity), c in zip(lines, got, strict=True):
        if c >= 0:
            assert affinity.strip() == f"[{c}]"


def test_slipctl_domains_narrows_the_claims(monkeypatch: pytest.MonkeyPatch) -> None:
    # one machine shared by several users: each gives its runs a range of their own
    monkeypatch.setenv("SLIPCTL_DOMAINS", "150")
    with pytest.raises(DomainsSettingError, match="SLIPCTL_DOMAINS='150'"):
        allowed_domains()                         # 150 is outside 1-101
    monkeypatch.setenv("SLIPCTL_DOMAINS", "97-99")
    assert allowed_domains() == range(97, 100)
    with claim_domain() as a, claim_domain() as b:
        assert {a.domain, b.domain} <= {97, 98, 99} and a.domain != b.domain
    for bad in ("x", "99-97", "0", "5-", "-5"):
        monkeypatch.setenv("SLIPCTL_DOMAINS", bad)
        with pytest.raises(DomainsSettingError):
            allowed_domains()
    monkeypatch.delenv("SLIPCTL_DOMAINS")
    assert allowed_domains() == range(1, 102)
