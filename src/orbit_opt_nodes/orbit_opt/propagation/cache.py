"""heyoka's on-disk cache of compiled integrators, shared by every propagator: a process
builds an integrator once (LLVM JIT, ~20 s for the larger systems) and the next process loads
it (~0.2 s). Directory: $ORBIT_OPT_JIT_CACHE, default ~/.cache/orbit_opt/heyoka."""
from __future__ import annotations

import os

import heyoka as hy

_CACHE_READY = False


def enable_disk_cache() -> None:
    """Point heyoka's disk cache at our directory (once per process; a read-only home only
    turns the cache off)."""
    global _CACHE_READY
    if _CACHE_READY:
        return
    path = os.environ.get("ORBIT_OPT_JIT_CACHE",
                          os.path.join(os.path.expanduser("~"), ".cache", "orbit_opt", "heyoka"))
    try:
        os.makedirs(path, exist_ok=True)
        hy.llvm_state.set_diskcache_path(path)
        hy.llvm_state.set_diskcache_enabled(True)
    except Exception:   # a read-only home must not stop the numerics
        pass
    _CACHE_READY = True
