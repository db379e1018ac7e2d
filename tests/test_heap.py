"""spacerl.heap: freed large blocks are reused instead of faulting in fresh pages (measured by the
process's minor page faults), and SPACERL_MALLOC=system leaves glibc's defaults alone."""

import os
import subprocess
import sys

import pytest

PROBE = """
import resource, sys, torch
from spacerl.heap import keep_freed_memory
took = keep_freed_memory()
assert keep_freed_memory() is took  # once per process
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(4):  # 100 MB, written, then freed (glibc's heap settles within three times)
    x = torch.ones(25_000_000); del x
counts = []
for _ in range(2):  # the same size again, twice: the most faults either took
    before = faults(); x = torch.ones(25_000_000); counts.append(faults() - before); del x
print(took, max(counts))
"""


def _probe(env_value):
    env = dict(os.environ)
    env.pop("SPACERL_MALLOC", None)
    if env_value is not None:
        env["SPACERL_MALLOC"] = env_value
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    took, faults = out.stdout.split()
    return took == "True", int(faults)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_memory_is_reused_and_the_default_can_be_kept():
    took, faults = _probe(None)
    assert took
    pages = 100_000_000 // os.sysconf("SC_PAGE_SIZE")
    assert faults < pages // 10  # the second 100 MB reuses the first's pages
    took, faults = _probe("system")
    assert not took
    assert faults > pages // 2  # glibc's default: a fresh mmap, every page faulted in again
