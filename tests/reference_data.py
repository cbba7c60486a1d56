"""Published reference values for the wall validation cases: the package's reference tables
(igcbsph/verify/reference/*.csv, each naming its source), as (x, value) arrays."""

import numpy as np

from igcbsph.verify.reference import table

# Ghia et al. (1982), Re = 100: u along x = 0.5 (Table I) and v along y = 0.5 (Table II), the
# points the tests compare at (the tables' interior points they always used)
_U, _V = table("ghia1982_re100_u.csv"), table("ghia1982_re100_v.csv")
GHIA_RE100_U = np.array([(y, u) for y, u in zip(_U["y"], _U["u"]) if y in (0.9531, 0.7344, 0.5, 0.2813, 0.1016)])
GHIA_RE100_V = np.array([(x, v) for x, v in zip(_V["x"], _V["v"]) if x in (0.9453, 0.8047, 0.5, 0.2344, 0.0938)])

# Martin & Moyce (1952), n^2 = 2: surge front Z = z/a against T = t sqrt(2 g / a)
_M = table("martin_moyce1952_n2_2.csv")
MARTIN_MOYCE_N2_2 = np.column_stack([_M["T"], _M["Z"]])
