"""Unsigned indices for the numba loops over pairs and rows.

numba indexes an array with a signed integer as Python does, a negative index counting from the
end, and so tests the sign at every access. In a loop over a row's pairs that test sits beside
each load and keeps the loop from running as the plain sequence of loads it is. Indices
converted with U are unsigned, their accesses untested; the values read, and so every sum, are
the same.
"""

import numpy as np

# U(i): i as an unsigned index (np.uint64). Arithmetic mixing it with signed integers gives
# floats in numba, so it is kept to indexing: U(start[i]) ... in a range, U(j[p]) in a subscript.
U = np.uint64
