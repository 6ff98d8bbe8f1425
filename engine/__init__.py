"""Heliodon engine: photometric radiosity for architectural daylighting.

Pure computation, no HTTP. The dataflow, one step per module::

    Scene -> PatchSet -> FormFactors -> direct light E0 -> B (solve)
          -> sensor illuminance -> metrics -> renders
"""

__version__ = "0.1.0"

from .memory import decline_numpy_huge_pages as _decline_numpy_huge_pages

_decline_numpy_huge_pages()  # see engine/memory.py: numbers unchanged, no compaction stalls
