"""Every compiled (numba) kernel of underact.

On a 2-link robot a numpy operation costs 0.3-0.8 us whatever its size,
about as much as a whole Pinocchio CRBA, and a control law written in numpy
needs fifteen of them. The kernels here run the same equations in compiled
loops instead, one module per concern: angles and coordinates, small dense
linear algebra, the outer loops, each control law, the swing-up references,
saturation, the RK4 integrator, and the rigid-body dynamics (the
recursions written once in ``dynamics``, on spatial bodies from
``rigid_body`` or planar ones from ``planar``; the closed form of two-link
chains in ``two_link``).

The readable layers never call a kernel with raw work buffers: each module
that they use ends in small typed wrappers (classes that own their buffers
and constants, or functions that check their arguments), and only those are
exported. Kernels index without bounds checks and check no shapes; the
wrappers' callers (the controllers, references and simulators) check their
inputs before calling them.
"""

from ._cache import drop_stale_cache, ensure_a_cache_folder

# Before any kernel module loads and numba reads its cache: a cached kernel
# may have inlined a module that has changed since, and numba may have no
# folder to cache them in (see _cache).
drop_stale_cache()
ensure_a_cache_folder()
