"""service.worker.steady_malloc: a worker started as a Dask nanny starts it
(``MALLOC_TRIM_THRESHOLD_=65536``) stops re-faulting every freed array's pages."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

PROBE = """
import json, resource, numpy as np
from service.worker import steady_malloc

def faults(steady):
    if steady:
        assert steady_malloc()
    start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(100):
        # 1 MiB: above 128 KiB, below MALLOC_MMAP_THRESHOLD_BYTES, and below the 4 MiB from
        # which numpy advises transparent huge pages (a huge page is one fault for 512)
        a = np.ones(2**17)
        del a
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - start

print(json.dumps([faults(False), faults(True)]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_steady_malloc_reuses_freed_arrays_under_the_nannys_trim_threshold():
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536", "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True, cwd=ROOT
    )
    before, after = json.loads(out.stdout.strip().splitlines()[-1])
    # 100 fresh 1 MiB mappings (256 pages each), each faulted in anew without the setting
    assert before >= 100 * 128
    # with it, the first array's pages are faulted once and then reused from the heap
    assert after < before / 20
