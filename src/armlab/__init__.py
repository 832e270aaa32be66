"""armlab: design and test controllers of robot manipulators (see README.md)."""

from armlab.numerics.target import prefer_wide_vectors as _prefer_wide_vectors

__version__ = "0.1.0"

_prefer_wide_vectors()  # before numba compiles anything; see armlab.numerics.target
