"""Contact of a body with a wall or another body: a spring-dashpot on the overlap of their cells,
with Coulomb friction on a tangential spring (Cundall & Strack 1979), as action and reaction.

Detection. Every vertex i of a part's boundary segments is tested against the other part's
segments: its signed distance (negative inside the other's cells, by `inside`) gives the
overlap xi_i = gap - distance, and where xi_i > 0 the vertex touches, pushed along the other's
outward normal n_i at its closest point. Both parts' vertices are tested, so that a disk's
one vertex on a fine floor and a fine floor's vertices under a coarse box are seen alike. The
force acts midway between the vertex and its closest point, on the one part and, reversed, on
the other: action and reaction on one line, so momentum and angular momentum are kept.

The overlap of a pair. A spring per vertex would make a box lying flat on a finely meshed
floor many times stiffer than a disk touching at one point; sharing one spring among the
touching vertices in proportion to their overlaps makes the stiffness independent of their
number, but the share then changes with the state and the elastic force has no potential: a
polygon rocking or rolling on a floor gains energy at every vertex it passes. Here the pair's
overlap is one number, the p-norm of the vertex overlaps weighted by the boundary length l_i
each vertex stands for (half of its two segments),

    xi = (sum_i l_i xi_i^p / L)^(1/p),    U = k xi^2 / 2,    f_i = -dU/dx_i = k xi g_i n_i,

with g_i = d xi / d xi_i = (l_i / L) (xi_i / xi)^(p-1) and L the size of the pair's smaller
body (the square root of its area). The sum is the quadrature of a line integral over the
overlap, so it converges as the meshes are refined, whatever the number of vertices; the power
p = 8 makes it nearly a maximum, so a flat face of any width, a corner and a disk's cap give
resultant stiffnesses k C^2 with C = sum_i g_i within a factor of about two of one another
(a contact lasting between about 0.8 and 1.2 times the set number of steps; a corner striking
while the body turns, its effective mass smaller, ends sooner), while keeping the
force continuous (g_i vanishes with xi_i: a vertex comes into contact with no force) and
elastic: U is a function of the positions. A tilted body presses hardest with its deepest
vertices (g_i ~ xi_i^7), which rights it; a box at rest carries its weight exactly, since the
force is what settles at the equilibrium. (Where one pair touches on two faces, a body in a
tank's corner, the deeper face takes nearly all, as it would with two springs.)

Spring and dashpot. The normal force on vertex i is g_i max(0, k xi + c dxi_i/dt): each vertex
has its own dashpot, weighted by its share g_i of the spring, so that a body rocking on a face
is damped too (xi, nearly a maximum, changes only to second order as it rocks). Pressed flat,
a face gives the resultant k C^2 xi_i + c C dxi_i/dt, whose damping ratio
c C / (2 sqrt(k C^2 m)) = c / (2 sqrt(k m)) does not depend on C. k and c are set from the
time step and the pair's effective mass m (the body's against a wall, m_a m_b / (m_a + m_b)
between bodies) so that a contact with C = 1 lasts `steps_per_contact` steps and rebounds
with the restitution e. The force never pulls, so a contact ends when the force vanishes, a
little before the overlap does; the damping ratio zeta is the one that gives e at that instant
of the damped oscillation (Schwager & Poeschel 2007), not the textbook
e = exp(-pi zeta / sqrt(1 - zeta^2)), which holds for a dashpot that pulls at the end of the
contact: with the pull removed it would rebound faster. On the step a contact begins, it has
lasted about xi / (dxi/dt), not a whole step, and the dashpot's rate is held to xi / dt.
Under gravity a contact lasting T_c loses about g T_c of the rebound speed to the weight, so a
slow impact rebounds with less than e; the number of steps bounds T_c.

Tangential spring. One spring per pair, at the centre of pressure sum g_i x_i / C and across
the mean normal: its force grows by -k_t v_t dt with the tangential relative velocity v_t
there, turns with the pair's normal, and with the dashpot -c_t v_t is capped at mu times the
sum of the vertices' normal forces (the spring then holds the cap); k_t and c_t are k C^2 and
c C, the resultant's, times tangential_stiffness. Sliding, the friction is mu times the normal force; slowing down,
the spring takes hold and the body stops and stays. The spring forces are the history a
restart keeps (state, restore).

In the step (Model.touch). The forces depend only on the positions and velocities at the
start of the step: `Contacts.forces` runs once a step, before the pressure solve, and
`totals(...)[body.part]` joins the forces the implicit coupling knows before it solves
(m z = F_fluid + F_contact + m g, coupling.Coupling.solve) and the force Body.advance takes.
The moments are about each part's reference point, a body's centroid (setup.parts). k grows as
1/dt^2: where dt changes, the stiffness follows it, and the tangential springs, kept as forces
rather than displacements, do not jump. The walls' totals are the reactions, booked with the
fluid's force on them.

Rolling resistance. A couple on the relative rotation, capped at mu_r R F_n (_rolling): a round
body on a flat floor is neutral, and without it the water's pressure noise rolls a resting disk
along the floor.

Fluid between close surfaces. The case's default gap is r_e: closer, the ghosts of an
integration point of one surface land in the other's cells, and the pressure of the layer
between them is not carried (docs/method.md, 8.5).
"""

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..walls.motion import place, point_kinematics, rotation
from ..walls.surface import closest_points, inside
from .forces import moment

P_NORM = 8  # p of the pair's overlap norm: nearly its deepest vertex, yet smooth
REACH = 0.625  # the segments looked at reach a quarter of the box's half-diagonal beyond it
ZETA_MAX = 0.99
ROLLING_DAMPING = 0.3  # damping ratio of the rolling spring (Ai et al. 2011)
MIN_RESTITUTION = 0.15  # about restitution(ZETA_MAX): a dashpot that never pulls keeps more


@dataclass(frozen=True)
class ContactSettings:
    restitution: float = 0.5  # e: normal rebound speed over impact speed
    friction: float = 0.3  # mu: Coulomb coefficient
    gap: float = 0.0  # distance at which contact begins [m]
    steps_per_contact: float = 30.0  # duration of a contact in time steps
    tangential_stiffness: float = 1.0  # k_t / k, and c_t / c
    rolling: float = 0.0  # mu_r: rolling resistance, the largest couple over R_r times the normal force

    def __post_init__(self):
        if not MIN_RESTITUTION <= self.restitution <= 1.0:
            raise ValueError(f"contact restitution {self.restitution} is not in [{MIN_RESTITUTION}, 1]")
        if min(self.friction, self.gap, self.tangential_stiffness, self.rolling) < 0.0:
            raise ValueError("contact friction, gap, tangential stiffness and rolling resistance must not be negative")
        if self.steps_per_contact < 4.0:
            raise ValueError(f"contact steps_per_contact {self.steps_per_contact} resolves no contact (at least 4)")


def _phase(zeta):
    """omega_d t at which the force k x + c dx/dt of a damped contact from x = 0 vanishes."""
    s = math.sqrt(1.0 - zeta * zeta)
    return math.pi - math.atan2(2.0 * zeta * s, 1.0 - 2.0 * zeta * zeta)


def restitution(zeta):
    """e of a spring-dashpot that never pulls: -dx/dt / v0 when its force vanishes."""
    s = math.sqrt(1.0 - zeta * zeta)
    p = _phase(zeta)
    return -math.exp(-zeta * p / s) * (math.cos(p) - zeta / s * math.sin(p))


@functools.lru_cache(maxsize=64)
def damping_ratio(e):
    """zeta with restitution(zeta) = e, by bisection (restitution falls as zeta grows)."""
    lo, hi = 0.0, ZETA_MAX
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if restitution(mid) > e else (lo, mid)
    return 0.5 * (lo + hi)


def spring(mass, dt, settings: ContactSettings):
    """(k, c) for a pair of effective mass m: the contact lasts steps_per_contact * dt and
    rebounds with e. x = v0/omega_d exp(-zeta omega_0 t) sin(omega_d t), omega_0^2 = k/m,
    c = 2 zeta m omega_0, ends at omega_d t = _phase(zeta)."""
    zeta = damping_ratio(settings.restitution)
    omega_d = _phase(zeta) / (settings.steps_per_contact * dt)
    omega_0 = omega_d / math.sqrt(1.0 - zeta * zeta)
    return mass * omega_0**2, 2.0 * zeta * mass * omega_0


@dataclass
class ContactForce:
    """The contact of `body` (a part index) with `other` this step: the force on the body and
    its moment about the body's centroid; the other takes -force, and other_torque about its
    reference point (its centroid if a body)."""

    body: int
    other: int
    force: np.ndarray  # (2,) on body [N/m]
    torque: float  # on body, about its centroid [N m/m]
    point: np.ndarray  # (2,) centre of pressure, where the tangential force acts
    other_torque: float  # on other, about its reference point
    normal_force: float  # C F, the sum of the vertices' normal forces [N/m]
    overlap: float  # the deepest vertex's xi_i [m]


def totals(contacts, n_parts):
    """(fx, fy, M) per part (P, 3): each body its contact forces, each other part the reactions."""
    out = np.zeros((n_parts, 3))
    for c in contacts:
        out[c.body] += (c.force[0], c.force[1], c.torque)
        out[c.other] += (-c.force[0], -c.force[1], c.other_torque)
    return out


def vertex_lengths(seg):
    """The boundary length l_i each segment's start vertex stands for: half of the segment and
    half of the one that ends there."""
    length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    ends = np.concatenate([seg[:, 0], seg[:, 1]])
    _, node = np.unique(ends, axis=0, return_inverse=True)
    node = node.reshape(-1)
    start, end = node[: len(seg)], node[len(seg):]
    ending = np.zeros(node.max() + 1)
    np.add.at(ending, end, length)  # the segment(s) ending at each node
    return 0.5 * (length + ending[start])


def touching(x, seg, region, gap):
    """Points x (n,2) closer than gap to a region (or inside it), against the region's segments
    seg that can be that close and its whole boundary `region` (for inside): their indices,
    overlap xi = gap - signed distance, the region's outward unit normal at the closest point,
    and the closest point."""
    lo = seg.reshape(-1, 2).min(axis=0) - gap
    hi = seg.reshape(-1, 2).max(axis=0) + gap
    near = np.flatnonzero(np.all((x >= lo) & (x <= hi), axis=1))
    if len(near) == 0:
        return near, np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2))
    xn = x[near]
    s, n, d = closest_points(xn, seg)
    into = inside(xn, region)
    xi = gap - np.where(into, -d, d)
    # closest_points' n is (x - s)/d, into the region for a point inside it, and the inward
    # normal of the face for a point on it; outward is then -n
    out_of = ~into & (np.sum(n * (xn - s), axis=1) > 0.5 * d)
    normal = np.where(out_of[:, None], n, -n)
    keep = xi > 0.0
    return near[keep], xi[keep], normal[keep], s[keep]


class _Shape:
    """What does not change of a part's boundary: its segments' bounding boxes in the reference
    configuration and the length each vertex stands for."""

    def __init__(self, part):
        seg0 = part.all_segments0
        self.seg0 = seg0
        self.lo0, self.hi0 = seg0.min(axis=1), seg0.max(axis=1)
        self.length = vertex_lengths(seg0)


class _Outline:
    """A part's boundary now: its vertices (each segment's start) placed, and its segments
    placed when asked for, the whole boundary or those near a point. A query circle is taken
    back to the reference configuration, so that a large wall far from every body costs no
    placing."""

    def __init__(self, index, part, shape, gap):
        self.index, self.part, self.shape = index, part, shape
        self.vertices = place(shape.seg0[:, 0], part.ref0, part.state)
        self.lo, self.hi = self.vertices.min(axis=0) - gap, self.vertices.max(axis=0) + gap
        self._all = None

    def all(self):
        if self._all is None:
            p = self.part
            self._all = place(self.shape.seg0.reshape(-1, 2), p.ref0, p.state).reshape(-1, 2, 2)
        return self._all

    def near(self, centre, radius):
        """The segments (now) whose bounding box comes within radius of centre, or None."""
        p, sh = self.part, self.shape
        c0 = p.ref0 + (centre - p.ref0 - p.state.c) @ rotation(p.state.theta)  # R^T (x - ref0 - c)
        out = np.maximum(np.maximum(sh.lo0 - c0, c0 - sh.hi0), 0.0)
        pick = np.flatnonzero(np.sum(out * out, axis=1) <= radius * radius)
        if len(pick) == 0:
            return None
        if self._all is not None:
            return self._all[pick]
        return place(sh.seg0[pick].reshape(-1, 2), p.ref0, p.state).reshape(-1, 2, 2)


class Contacts:
    """The contacts between parts, step after step, with each pair's tangential spring."""

    def __init__(self, settings: ContactSettings):
        self.settings = settings
        self.spring = {}  # (body part, other part) -> tangential spring force (2,) and rolling couple
        self._shapes = {}  # part index -> _Shape

    def state(self) -> dict:
        keys = sorted(self.spring)
        return {"pairs": np.array(keys, dtype=np.int64).reshape(-1, 2),
                "spring": np.array([self.spring[k] for k in keys], dtype=np.float64).reshape(-1, 3)}

    def restore(self, data: dict):
        pairs, springs = np.asarray(data["pairs"]), np.asarray(data["spring"], dtype=np.float64)
        springs = springs.reshape(-1, 3)
        self.spring = {(int(a), int(b)): springs[n].copy() for n, (a, b) in enumerate(pairs.reshape(-1, 2))}

    def _shape(self, k, part):
        shape = self._shapes.get(k)
        if shape is None or shape.seg0 is not part.all_segments0:
            shape = self._shapes[k] = _Shape(part)
        return shape

    def forces(self, parts, bodies, dt, held_too=False):
        """Contact forces (list of ContactForce) of every touching pair with a free body, from
        the parts' current states; the tangential springs advance by dt, so call once a step.
        parts: the Boundary's parts; bodies: the Body of every part with no motion (more may
        be given; a part with a motion is a wall, whatever moves it). Two bodies both held
        (before their release) do not touch, as two walls do not, unless held_too."""
        of_part = {b.part: b for b in bodies}
        gap = self.settings.gap
        outlines = [_Outline(k, p, self._shape(k, p), gap) for k, p in enumerate(parts)]
        found, touched = [], set()
        for a in range(len(parts)):
            for b in range(a + 1, len(parts)):
                body, other = (a, b) if parts[a].motion is None else (b, a)
                if parts[body].motion is not None:
                    continue  # two walls
                if not held_too and other in of_part and not (of_part[body].active.any() or of_part[other].active.any()):
                    continue  # two held bodies
                oa, ob = outlines[a], outlines[b]
                if np.any(oa.hi < ob.lo) or np.any(ob.hi < oa.lo):
                    continue
                c = self._pair(of_part, outlines[body], outlines[other], dt)
                if c is not None:
                    found.append(c)
                    touched.add((body, other))
        self.spring = {k: f for k, f in self.spring.items() if k in touched}  # a contact that ended forgets
        return found

    def _pair(self, of_part, ob, oo, dt):
        """The ContactForce on the body of outline ob from the part of outline oo, or None
        where they do not touch."""
        gap = self.settings.gap
        xi, length, normal, point = [], [], [], []
        for mine, theirs, sign in ((ob, oo, 1.0), (oo, ob, -1.0)):
            # theirs' segments near mine's vertices: a vertex deeper in theirs than a quarter of
            # mine's size is no contact, so none farther is needed
            seg = theirs.near(0.5 * (mine.lo + mine.hi), REACH * np.linalg.norm(mine.hi - mine.lo))
            if seg is None:
                continue
            k, xi_k, n_k, s_k = touching(mine.vertices, seg, theirs.all(), gap)
            if len(k):
                xi.append(xi_k)
                length.append(mine.shape.length[k])
                normal.append(sign * n_k)  # on body: theirs' outward normal, or reversed
                point.append(0.5 * (mine.vertices[k] + s_k))
        if not xi:
            return None
        xi, length = np.concatenate(xi), np.concatenate(length)
        normal, point = np.concatenate(normal), np.concatenate(point)
        body, other = of_part[ob.index], of_part.get(oo.index)
        wall = oo.part.motion is not None
        mass = body.mass if wall else body.mass * other.mass / (body.mass + other.mass)
        size = math.sqrt(body.props.area if wall else min(body.props.area, other.props.area))
        k, c = spring(mass, dt, self.settings)

        # the pair's overlap, its sensitivities g_i and its rate
        deepest = xi.max()
        ratio = xi / deepest  # scaled, so that xi^p does not underflow
        norm_p = float(length @ ratio**P_NORM) / size
        overlap = deepest * norm_p ** (1.0 / P_NORM)
        g = (length / size) * ratio ** (P_NORM - 1) * norm_p ** (1.0 / P_NORM - 1.0)
        C = float(g.sum())
        v_rel = (point_kinematics(point, ob.part.ref0, ob.part.state)[0]
                 - point_kinematics(point, oo.part.ref0, oo.part.state)[0])
        rate = np.minimum(-np.sum(v_rel * normal, axis=1), xi / dt)
        F = g * np.maximum(0.0, k * overlap + c * rate)
        f_i = F[:, None] * normal
        f_n = float(F.sum())

        # tangential spring at the centre of pressure, across the mean normal
        centre = (g @ point) / C
        n_mean = g @ normal
        n_mean = n_mean / max(np.linalg.norm(n_mean), 1e-300)
        v_c = (point_kinematics(centre[None], ob.part.ref0, ob.part.state)[0][0]
               - point_kinematics(centre[None], oo.part.ref0, oo.part.state)[0][0])
        v_t = v_c - (v_c @ n_mean) * n_mean
        k_t, c_t = self.settings.tangential_stiffness * k * C**2, self.settings.tangential_stiffness * c * C
        history = self.spring.get((ob.index, oo.index), np.zeros(3))
        held = history[:2]
        turned = held - (held @ n_mean) * n_mean  # the spring turns with the contact
        if np.linalg.norm(turned) > 0.0:
            turned *= np.linalg.norm(held) / np.linalg.norm(turned)
        spring_t = turned - k_t * dt * v_t
        f_t = spring_t - c_t * v_t
        cap = self.settings.friction * f_n
        if np.linalg.norm(f_t) > cap:
            f_t *= cap / np.linalg.norm(f_t)  # sliding: Coulomb's limit, and the spring holds it
            spring_t = f_t + c_t * v_t
        rolling = self._rolling(history[2], body, other, wall, oo.part.state.omega, k * C**2, f_n, dt)
        self.spring[(ob.index, oo.index)] = np.array([spring_t[0], spring_t[1], rolling[0]])

        force = f_i.sum(axis=0) + f_t
        x_body = body.x
        x_other = oo.part.ref0 + oo.part.state.c if wall else other.x
        # the rolling resistance is a couple: the same moment about any point
        torque = moment(point - x_body, f_i) + moment((centre - x_body)[None], f_t[None]) + rolling[1]
        other_torque = -(moment(point - x_other, f_i) + moment((centre - x_other)[None], f_t[None])) - rolling[1]
        return ContactForce(ob.index, oo.index, force, torque, centre, other_torque, f_n, float(deepest))

    def _rolling(self, held, body, other, wall, omega_other, k_n, f_n, dt):
        """(spring couple kept, couple on the body) of the rolling resistance (Ai et al. 2011,
        model C): a rotational spring on the relative rotation, k_r = 2.25 (mu_r R_r)^2 k_n, its
        couple capped at mu_r R_r f_n, with a dashpot of damping ratio ROLLING_DAMPING on the
        moment of inertia about the contact while below the cap (none at the cap). R_r: the body's radius
        sqrt(A/pi), R_a R_b / (R_a + R_b) between two bodies."""
        mu_r = self.settings.rolling
        if mu_r == 0.0 or f_n <= 0.0:
            return 0.0, 0.0
        radius = math.sqrt(body.props.area / math.pi)
        inertia = body.props.inertia + body.mass * radius * radius
        if not wall:
            r_o = math.sqrt(other.props.area / math.pi)
            radius = radius * r_o / (radius + r_o)
            inertia = min(inertia, other.props.inertia + other.mass * r_o * r_o)
        omega_r = body.omega - omega_other
        k_r = 2.25 * (mu_r * radius) ** 2 * k_n
        cap = mu_r * radius * f_n
        spring_r = held - k_r * omega_r * dt
        if abs(spring_r) >= cap:
            spring_r = math.copysign(cap, spring_r)  # rolling: the largest couple, held by the spring
            return spring_r, spring_r
        return spring_r, spring_r - 2.0 * ROLLING_DAMPING * math.sqrt(k_r * inertia) * omega_r


def starting_contacts(parts, bodies, settings: ContactSettings, dt):
    """(body, other, overlap) by name for the pairs that touch at the start (closer than the
    gap), where a body of the pair is held: the contact pushes from its release on."""
    held = {b.part for b in bodies if b.release > 0.0}
    found = Contacts(settings).forces(parts, bodies, dt, held_too=True)
    return [(parts[f.body].name, parts[f.other].name, f.overlap) for f in found if f.body in held or f.other in held]
