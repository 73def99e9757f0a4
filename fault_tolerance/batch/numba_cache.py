"""numba's on-disk cache for the compiled kernel, invalidated by any change of the kernel.

numba checks a cached function against the source file of that function only: a change
in a function it calls from another file, or in a constant it reads from another module
(MINOR_EPS, the certificate's width), would leave the old machine code in use. The
locators here give every function of the ``numba_*.py`` modules of this package one
source stamp instead: a hash of all those files, of the constants they read and of the
numba version (:func:`fingerprint`). :func:`install` puts them first in numba's list of
locators; it must run before those modules are imported.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

from numba.core import caching

from fault_tolerance.batch import factor, sigma_min
from fault_tolerance.core import numerics, trig

_HERE = Path(__file__).resolve().parent


def _ours(py_file: str) -> bool:
    """True for the source file of a compiled-kernel module of this package."""
    path = Path(py_file).resolve()
    return path.parent == _HERE and path.name.startswith("numba_") and path.suffix == ".py"


@lru_cache(maxsize=1)
def fingerprint() -> str:
    """Hash of every numba_*.py source, the constants they read and the numba version."""
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_HERE.glob("numba_*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    constants = (numerics.MINOR_EPS, numerics.RANK_RTOL, factor.TINY_ROW, factor.HUGE_ROW,
                 sigma_min.CERTIFY, sigma_min.SQUARINGS, trig.D1, trig.D2, trig.D3,
                 trig.TWO_OVER_PI, trig.ROUND, trig.REDUCED, trig.SIN, trig.COS)
    h.update(repr(constants).encode())
    return h.hexdigest()


class _Stamped:
    """Mixin: the source stamp of every kernel function is :func:`fingerprint`."""

    def get_source_stamp(self) -> str:
        return fingerprint()

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _ours(py_file):
            return None
        return super().from_function(py_func, py_file)


class InTreeKernelLocator(_Stamped, caching.InTreeCacheLocator):
    """The package's own ``__pycache__`` (when writable), stamped by :func:`fingerprint`."""


class UserWideKernelLocator(_Stamped, caching.UserWideCacheLocator):
    """The user-wide numba cache directory, stamped by :func:`fingerprint`."""


def install() -> None:
    """Put the kernel locators first in numba's locator list (once; respects CACHE_DIR).

    With ``NUMBA_CACHE_DIR`` set, numba's own user-provided locator keeps precedence (its
    stamp is the source file's hash only).
    """
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    classes = impl._locator_classes
    if InTreeKernelLocator in classes:
        return
    at = 1 if os.environ.get("NUMBA_CACHE_DIR") else 0
    classes[at:at] = [InTreeKernelLocator, UserWideKernelLocator]


__all__ = ["InTreeKernelLocator", "UserWideKernelLocator", "fingerprint", "install"]
