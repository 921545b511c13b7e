"""Every chunk, strip, block and cache size of the streaming work, in one place.

Each is a memory / speed trade-off, never a result: every streamed path gives the same
output bytes whatever these are (the tests vary them). Units in brackets; each comment
says what the size bounds and, where it was measured, the measurement.
"""

from __future__ import annotations

# ----------------------------------------------------------------- chunked statistics
#: values read and reduced at once by saropt.streaming.stats [-] (8 MB of float64)
CHUNK_VALUES = 1 << 20
