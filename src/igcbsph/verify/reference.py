"""What the verification cases are compared with: published data (the CSV files beside this
module, each opening with a `# source:` and a `# units:` line) and analytic solutions."""

import math
from dataclasses import dataclass
from importlib import resources

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


@dataclass
class Table:
    name: str  # the file's name
    source: str  # the `# source:` line
    units: str  # the `# units:` line
    columns: dict  # name -> (n,) array

    def __getitem__(self, column):
        return self.columns[column]


def table(name) -> Table:
    """A reference file of this package by its name (e.g. "ghia1982_re100_u.csv")."""
    text = (resources.files("igcbsph.verify") / "reference" / name).read_text()
    lines = text.splitlines()
    comments = [line[1:].strip() for line in lines if line.startswith("#")]
    source = next(c[len("source:"):].strip() for c in comments if c.startswith("source:"))
    units = next(c[len("units:"):].strip() for c in comments if c.startswith("units:"))
    rows = [line for line in lines if line and not line.startswith("#")]
    names = rows[0].split(",")
    values = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    return Table(name, source, units, {n: values[:, k] for k, n in enumerate(names)})


# ------------------------------------------------------------------ analytic solutions

def hydrostatic_pressure(y, rho, g, depth):
    """p = rho g (H - y) under a free surface at y = H."""
    return rho * g * (depth - y)


def couette(y, t, U, L, nu, terms=400):
    """Start-up of plane Couette flow: the lower plate at rest, the upper (y = L) at U from t = 0;
    t = inf gives the steady, linear profile (Fourier series of the diffusion equation)."""
    u = U * y / L
    if t == math.inf:
        return u
    for n in range(1, terms + 1):
        u = u + 2.0 * U * (-1) ** n / (n * math.pi) * np.sin(n * math.pi * y / L) * math.exp(-nu * (n * math.pi / L) ** 2 * t)
    return u


def poiseuille(y, t, F, L, nu, terms=400):
    """Start-up of plane Poiseuille flow between plates at y = 0 and L driven by a body force F
    per unit mass from rest; t = inf gives the steady parabola F/(2 nu) y (L - y)."""
    u = F / (2.0 * nu) * y * (L - y)
    if t == math.inf:
        return u
    for n in range(1, terms + 1, 2):
        u = u - 4.0 * F * L**2 / (nu * (n * math.pi) ** 3) * np.sin(n * math.pi * y / L) * math.exp(-nu * (n * math.pi / L) ** 2 * t)
    return u


def taylor_green_rate(nu, wavelength=1.0):
    """Decay rate of the Taylor-Green vortex's largest speed, u ~ exp(-2 nu k^2 t), k = 2 pi / L."""
    k = 2.0 * math.pi / wavelength
    return 2.0 * nu * k * k


def elliptical_drop(t_end, a0=100.0):
    """Monaghan (1994)'s drop of unit radius under u = A x, v = -A y: A' = A^2 (b^2 - a^2) / (a^2 +
    b^2), a' = A a, b' = -A b, from A = -a0. Returns the semi-axes (a along x, b along y) at t_end."""

    def rhs(_, s):
        A, a, b = s
        return [A * A * (b * b - a * a) / (a * a + b * b), A * a, -A * b]

    sol = solve_ivp(rhs, [0.0, t_end], [-a0, 1.0, 1.0], rtol=1e-11, atol=1e-12)
    return float(sol.y[1, -1]), float(sol.y[2, -1])


def standing_wave_frequency(g, wavenumber, depth):
    """omega of a linear standing wave, omega^2 = g k tanh(k H) (deep-to-shallow dispersion)."""
    return math.sqrt(g * wavenumber * math.tanh(wavenumber * depth))


def floating_draft(radius, density_ratio):
    """Archimedes' draft d of a floating disk: the circular segment of depth d holds the fraction
    density_ratio (rho_body / rho_water) of the disk's area."""

    def excess(d):
        theta = 2.0 * math.acos(1.0 - d / radius)  # the angle the wetted arc subtends
        return 0.5 * radius**2 * (theta - math.sin(theta)) - density_ratio * math.pi * radius**2

    return brentq(excess, 0.0, 2.0 * radius, xtol=1e-14)


def observed_order(spacings, errors):
    """The least-squares slope of log(error) against log(spacing)."""
    return float(np.polyfit(np.log(spacings), np.log(errors), 1)[0])
