"""The engine's one process-level memory setting: numpy's transparent-huge-page advice.

numpy advises the kernel to back every array of 4 MiB or more with transparent huge pages
(``madvise(MADV_HUGEPAGE)``). Where the kernel compacts memory on the first touch of an
advised page (Linux ``/sys/kernel/mm/transparent_hugepage/defrag = madvise``, the common
default), each fresh large array waits for compaction page by page: on the 2-core CI
machine a cold annual run of the sidelit office spent 1.5–2 s of its 5 s there, and the
form-factor stage 3.8 of its 16 CPU-s at 50k patches (``benchmarks/scale_bench.py
--profile``). The engine's large arrays (CSR matrices, dense LUs, ray batches) are written
once and streamed, so huge pages buy them nothing; ``import engine`` therefore declines
the advice for the process, once, unless numpy was told otherwise by the user
(``NUMPY_MADVISE_HUGEPAGE`` set in the environment, numpy's own switch, is respected).
Numbers are unaffected: only where the pages come from changes.
"""

from __future__ import annotations

import os

import numpy as np


def decline_numpy_huge_pages(environ=os.environ) -> bool:
    """Turn numpy's huge-page advice off for this process unless ``NUMPY_MADVISE_HUGEPAGE``
    is set in ``environ`` (then numpy already follows it). Returns whether the advice is
    on afterwards; False where this numpy has no switch (nothing to decline)."""
    core = getattr(np, "_core", None) or np.core  # numpy 2 / numpy 1
    switch = getattr(core.multiarray, "_set_madvise_hugepage", None)
    if switch is None:  # pragma: no cover - a numpy without the switch advises nothing
        return False
    if "NUMPY_MADVISE_HUGEPAGE" in environ:
        on = switch(False)  # reads the current state ...
        switch(on)  # ... and restores it: the user's choice stands
        return bool(on)
    switch(False)
    return False
