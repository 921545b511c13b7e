"""numba options shared by the kernels (issue 19)."""

#: error model of a serial kernel that is the body of a parallel loop (the parallel kernel
#: only calls it, so that numba's parfor passes see a one-call body and compile fast):
#: numba compiles the body of a ``prange`` loop with the "numpy" model (a division by zero
#: gives inf or NaN, no exception), so the body moved into its own kernel keeps it and
#: returns what the inline body did
PARALLEL_BODY_ERRORS = "numpy"
