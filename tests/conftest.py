"""Test-wide settings: compiled loops go to a cache inside the repository.

numba compiles one simulation loop per controller law and armlab keeps it in
``$ARMLAB_CACHE_DIR``.  Unless you have set that variable yourself, the tests use
``<repo>/.cache/armlab`` (git-ignored), never the cache in your home folder: a test run
neither reads stale loops from there nor fills it.  The first run compiles (15-20 s per
law); later runs reuse the folder.  Delete it to start afresh.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The repository's own compile cache for test runs.
REPO_CACHE = Path(__file__).resolve().parents[1] / ".cache" / "armlab"

os.environ.setdefault("ARMLAB_CACHE_DIR", str(REPO_CACHE))
