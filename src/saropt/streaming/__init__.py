"""The streaming layer (docs/design.md, "Streaming layer"): what every stage uses to work on
data larger than memory.

- :mod:`saropt.streaming.windows`: image windows ``(r0, r1, c0, c1)`` (half-open [px]),
  square blocks and row strips that tile an image, a window grown by a halo and aligned;
- :mod:`saropt.streaming.readers`: the reader protocol (``read(r0, r1, c0, c1)`` and
  ``.shape``) and the 1-D chunked-values protocol, with their in-memory implementations;
- :mod:`saropt.streaming.stats`: exact chunked statistics (sums, mean, STD, RMSE,
  quantiles and tail percentiles equal to numpy's whole-array ones, bit for bit);
- :mod:`saropt.streaming.sizes`: every chunk, strip, block and cache size, in one place.

The on-disk ground bins are in :mod:`saropt.io.scratch_bins` (only ``saropt.io`` opens
files). Nothing here imports another saropt package but :mod:`saropt.errors`.
"""
