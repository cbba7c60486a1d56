"""Published reference values for the wall validation cases, with their sources.

Each table is copied from the cited paper; nothing here is computed or fitted.
"""

import numpy as np

# ------------------------------------------------------------------ lid-driven cavity, Re = 100
# U. Ghia, K. N. Ghia and C. T. Shin, "High-Re solutions for incompressible flow using the
# Navier-Stokes equations and a multigrid method", J. Comput. Phys. 48 (1982) 387-411,
# Table I (u along the vertical centreline x = 0.5) and Table II (v along the horizontal
# centreline y = 0.5), column Re = 100; unit square, lid speed 1. A subset of the points.
GHIA_RE100_U = np.array([  # (y, u(0.5, y))
    (0.9531, 0.68717),
    (0.7344, 0.00332),
    (0.5000, -0.20581),
    (0.2813, -0.15662),
    (0.1016, -0.06434),
])
GHIA_RE100_V = np.array([  # (x, v(x, 0.5))
    (0.9453, -0.10313),
    (0.8047, -0.24533),
    (0.5000, 0.05454),
    (0.2344, 0.17527),
    (0.0938, 0.12317),
])

# ------------------------------------------------------------------ dam break, n^2 = 2
# J. C. Martin and W. J. Moyce, "Part IV. An experimental study of the collapse of liquid
# columns on a rigid horizontal plane", Phil. Trans. R. Soc. Lond. A 244 (1952) 312-324:
# surge-front position Z = z/a against T = t sqrt(2 g / a) for a column of width a and height
# n^2 a, n^2 = 2; z is measured from the back wall of the column.
MARTIN_MOYCE_N2_2 = np.array([  # (T, Z)
    (0.832, 1.217),
    (1.219, 1.474),
    (1.997, 2.292),
    (2.547, 2.995),
    (3.345, 4.134),
    (4.034, 4.944),
])
