"""The two ways underact compiles a kernel.

Compiled on first use for the argument types, cached on disk. The "numpy"
error model makes a division by zero give inf or nan (which the callers'
finiteness checks report) instead of raising, which lets LLVM optimize the
loops: twice as fast on the batched laws. ``inlined`` kernels are also
inlined into the kernels that call them (the batched loops), where a call
per state would cost more than the law.
"""

from numba import njit

kernel = njit(cache=True, error_model="numpy")
inlined = njit(cache=True, error_model="numpy", inline="always")
