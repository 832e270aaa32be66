"""armlab's own compiled functions are cached under ``$ARMLAB_CACHE_DIR`` (README), like the
generated loops; the user's functions keep numba's rules (``armlab.numerics.cache``)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import armlab
from armlab.numerics.cache import COMPILED_FROM, digest_sources, sources_digest

PACKAGE = Path(armlab.__file__).resolve().parent

SCRIPT = textwrap.dedent(
    """
    import sys
    from numba import njit
    from armlab.numerics.fastmath import fmax
    import user_mod

    assert fmax(1.0, 2.0) == 2.0  # a cached function of the package, compiled here
    assert user_mod.twice(2.0) == 4.0
    print(fmax.stats.cache_path)
    print(user_mod.twice.stats.cache_path)
    """
)


def test_package_cache_goes_to_armlab_cache_dir(tmp_path):
    user = tmp_path / "user"
    user.mkdir()
    (user / "user_mod.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2.0 * x\n"
    )
    root = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["ARMLAB_CACHE_DIR"] = str(root)
    env["PYTHONPATH"] = os.pathsep.join([str(user), str(PACKAGE.parent)])
    before = set(PACKAGE.rglob("fastmath.fmax-*.nbi"))
    p = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                       env=env, timeout=300, cwd=tmp_path)  # fmt: skip
    assert p.returncode == 0, p.stderr
    pkg_path, user_path = p.stdout.split()
    assert Path(pkg_path) == root / "numba" / sources_digest() / "armlab" / "numerics"
    assert list(Path(pkg_path).glob("fastmath.fmax-*.nbi"))
    assert set(PACKAGE.rglob("fastmath.fmax-*.nbi")) == before  # nothing new in the source
    assert Path(user_path) == user / "__pycache__"  # numba's own rule for the user's code


def test_cache_folder_changes_with_any_source_that_compiled_code_is_built_from(tmp_path):
    # numba checks a cached function against its own file only: an edit of a helper in
    # another file (fastmath.py under the plant step) must still give a new cache folder
    pkg = tmp_path / "armlab"
    for sub in (*COMPILED_FROM, "cli"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "mod.py").write_text(f"X = {sub!r}\n")
    first = digest_sources(pkg)
    (pkg / "cli" / "mod.py").write_text("X = 'edited'\n")  # not compiled code
    assert digest_sources(pkg) == first
    for sub in COMPILED_FROM:
        (pkg / sub / "mod.py").write_text("X = 'edited'\n")
        now = digest_sources(pkg)
        assert now != first, sub
        first = now
    (pkg / "numerics" / "new.py").write_text("")  # a new file counts too
    assert digest_sources(pkg) != first
