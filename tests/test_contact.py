"""Dry contact (bodies.contact): bounce, friction, a stack at rest and action and reaction, with
no fluid; Body.advance takes the contact forces and gravity directly."""

import math

import numpy as np
import pytest

from igcbsph.bodies.contact import (
    Contacts,
    ContactSettings,
    damping_ratio,
    restitution,
    starting_contacts,
    totals,
)
from igcbsph.bodies.rigid import Body, mass_properties
from igcbsph.config.problem import Motion
from igcbsph.walls.boundary import make_part
from igcbsph.walls.meshes import box, disk, tank

G = np.array([0.0, -9.81])
DT = 2e-4  # a fluid run's step for bodies of about 0.1 m
FLAT = math.pi / 32  # turns the O-grid disk of 0.05 m in 0.01 m cells onto a face (a vertex is at the bottom)


def wall(mesh):
    return make_part(mesh.name, mesh, True, 1, None, Motion(), (0.0, 0.0), 0.03, "wall", None)


def add_body(parts, mesh, density, symplectic=True):
    """A free body on its own part, appended to parts, with its reference point at its centroid."""
    props = mass_properties(mesh, 1, density)
    part = make_part(mesh.name, mesh, True, 1, props.centroid, None, (0.0, 0.0), 0.03, "body", None)
    parts.append(part)
    return Body(mesh.name, len(parts) - 1, density, props, np.ones(3, dtype=np.bool_), symplectic, part.state)


def floor(cell=0.01):
    """A tank 1 x 0.3 m inside, its floor at y = 0."""
    return wall(tank((0.0, 0.0), (1.0, 0.3), 0.03, cell, name="tank"))


def step(contacts, parts, bodies, dt=DT, g=G):
    """One dry step: contact forces at the start of the step, then (31)-(32) for every body."""
    found = contacts.forces(parts, bodies, dt)
    total = totals(found, len(parts))
    for b in bodies:
        b.advance(total[b.part, :2], total[b.part, 2], g, dt)
    return found, total


def test_damping_ratio_gives_the_restitution_of_a_dashpot_that_never_pulls():
    """The damped oscillation from x = 0 at v0, stopped where k x + c v first vanishes, leaves at
    e v0 (integrated finely here); without the pull the textbook zeta would rebound faster."""
    for e in (0.3, 0.5, 0.9):
        zeta = damping_ratio(e)
        assert restitution(zeta) == pytest.approx(e, rel=1e-12)
        w0, dt = 1.0, 1e-5
        x, v = 0.0, 1.0
        while True:
            a = -w0 * w0 * x - 2 * zeta * w0 * v
            if w0 * w0 * x + 2 * zeta * w0 * v < 0.0 and x > 0.0:
                break
            v += dt * a
            x += dt * v
        assert -v == pytest.approx(e, rel=1e-3)
        textbook = -math.log(e) / math.sqrt(math.pi**2 + math.log(e) ** 2)
        assert zeta > textbook  # the textbook zeta, too little here, would rebound faster


def drop(e, h0, dt, t_end, g=G, v0=0.0):
    """A disk of 0.05 m (1000 kg/m^3) on a face, its lowest face h0 above the floor:
    (bottom heights, floor force, body, contacts, parts) per step."""
    parts = [floor()]
    R = 0.05
    bottom = R * math.cos(FLAT)
    b = add_body(parts, disk((0.5, bottom + h0), R, 0.01), 1000.0)
    b.state.theta = FLAT
    b.state.v = np.array([0.0, v0])
    contacts = Contacts(ContactSettings(restitution=e))
    n = round(t_end / dt)
    heights, force = np.empty(n), np.empty(n)
    for s in range(n):
        _, total = step(contacts, parts, [b], dt, g)
        heights[s] = b.x[1] - bottom
        force[s] = -total[0, 1]
    return heights, force, b, contacts, parts


def rebound(e, h0=0.1, dt=DT, t_end=0.45):
    heights, force, *_ = drop(e, h0, dt, t_end)
    touching = force > 0.0
    first = np.argmax(touching)
    leave = first + np.argmax(~touching[first:])
    return heights[leave:].max(), leave - first


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_dry_bounce_rebounds_to_e_squared_h0(e):
    """A disk dropped 0.1 m onto the floor rises to e^2 h0 within 5 % (the weight takes about
    g T_c of the rebound speed during the contact), in 20-40 steps of contact."""
    h0 = 0.1
    h1, steps = rebound(e, h0)
    assert abs(h1 / (e * e * h0) - 1.0) < 0.05, h1 / (e * e * h0)
    assert 20 <= steps <= 40


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_restitution_without_gravity(e):
    """At 1 m/s onto the floor with no weight the rebound speed is e v0 within 2 %."""
    _, _, b, _, _ = drop(e, 1e-4, DT, 0.02, g=np.zeros(2), v0=-1.0)
    assert abs(b.v[1] / e - 1.0) < 0.02, b.v[1] / e


def test_dry_bounce_comes_to_rest_carrying_its_weight():
    """e = 0.5: after 1 s the disk is at rest and the floor carries m g within 0.5 %."""
    heights, force, b, _, _ = drop(0.5, 0.1, DT, 1.0)
    weight = b.mass * 9.81
    assert abs(force[-1] / weight - 1.0) < 0.005, force[-1] / weight
    assert np.linalg.norm(b.v) < 1e-6 and abs(b.omega) < 1e-6
    assert np.ptp(heights[-1000:]) < 1e-9  # no drift over the last 0.2 s


def slide(mu, v0=0.5, t_end=0.4, symplectic=True, cell=0.01, split=None):
    """A box 0.1 x 0.05 m (1000 kg/m^3) launched at v0 along the floor: (t, x, vx, body)."""
    parts = [floor(cell)]
    b = add_body(parts, box((0.3, 0.0), (0.1, 0.05), 0.01), 1000.0, symplectic)
    b.state.v = np.array([v0, 0.0])
    contacts = Contacts(ContactSettings(friction=mu))
    n = round(t_end / DT)
    x, vx = np.empty(n), np.empty(n)
    for s in range(n):
        if split is not None and s == split:
            contacts = restarted(contacts)
        step(contacts, parts, [b])
        x[s], vx[s] = b.x[0], b.v[0]
    return DT * np.arange(1, n + 1), x, vx, b


def restarted(contacts):
    """A new Contacts with the state of the old one, as a restart would make it."""
    data = {k: np.array(v) for k, v in contacts.state().items()}
    again = Contacts(contacts.settings)
    again.restore(data)
    return again


def test_friction_decelerates_at_mu_g_and_stops():
    """mu = 0.3: the sliding box slows at mu g within 5 %, stops where v0^2 / (2 mu g) puts it,
    and stays."""
    mu, v0 = 0.3, 0.5
    t, x, vx, _ = slide(mu, v0)
    t_stop = v0 / (mu * 9.81)
    window = (t > 0.2 * t_stop) & (t < 0.8 * t_stop)
    decel = -np.polyfit(t[window], vx[window], 1)[0]
    assert abs(decel / (mu * 9.81) - 1.0) < 0.05, decel / (mu * 9.81)
    assert abs((x[-1] - x[0]) / (v0**2 / (2 * mu * 9.81)) - 1.0) < 0.05
    after = t > t_stop + 0.1
    assert np.all(np.abs(vx[after]) < 1e-6)
    assert np.ptp(x[after]) < 1e-7


def test_friction_does_not_depend_on_the_floor_mesh():
    """The same slide on a floor of four times finer cells stops within 2 % of the same place."""
    coarse = slide(0.3, t_end=0.3)[1][-1]
    fine = slide(0.3, t_end=0.3, cell=0.0025)[1][-1]
    assert abs((fine - 0.35) / (coarse - 0.35) - 1.0) < 0.02


def test_restart_equals_an_uninterrupted_slide():
    """The tangential springs kept by state() and given back by restore() continue the run bit
    for bit."""
    split = int(0.1 / DT)  # mid-slide
    whole = slide(0.3, t_end=0.25)
    again = slide(0.3, t_end=0.25, split=split)
    np.testing.assert_array_equal(whole[1], again[1])


def stack(t_end, dt):
    """Two 5 kg/m boxes on the floor: a 0.1 x 0.05 m box and on it a 0.08 x 0.05 m one."""
    parts = [floor()]
    bottom = add_body(parts, box((0.45, 0.0), (0.1, 0.05), 0.01), 1000.0)
    top = add_body(parts, box((0.46, 0.05), (0.08, 0.05), 0.01), 1250.0)
    contacts = Contacts(ContactSettings())
    n = round(t_end / dt)
    history = []
    for s in range(n):
        found, total = step(contacts, parts, [bottom, top], dt)
        history.append((found, total, bottom.x.copy(), top.x.copy()))
    return history, bottom, top


@pytest.mark.parametrize("watch", [0.5, pytest.param(2.0, marks=pytest.mark.slow)])
def test_stack_at_rest_carries_m_g_and_2_m_g(watch):
    """Settled (1 s) and watched `watch` s more: top on bottom m g, bottom on floor 2 m g within
    0.5 %, no drift (1e-9 m); and every step the contact forces of bodies and walls sum to zero
    to round-off."""
    settle, dt = 1.0, 5e-4
    history, bottom, top = stack(settle + watch, dt)
    weight = bottom.mass * 9.81
    assert top.mass == pytest.approx(bottom.mass, rel=1e-12)
    settled = history[round(settle / dt):]
    for found, total, _, _ in settled[::100]:
        pair = {(c.body, c.other): c for c in found}
        on_floor = pair[(1, 0)].force[1]
        top_on_bottom = -pair[(1, 2)].force[1]  # the reaction of the top box on the bottom one
        assert abs(on_floor / (2 * weight) - 1.0) < 0.005
        assert abs(top_on_bottom / weight - 1.0) < 0.005
        assert abs(-total[0, 1] / (2 * weight) - 1.0) < 0.005  # the floor's booked reaction
    drift = max(max(np.abs(h[2] - settled[0][2]).max(), np.abs(h[3] - settled[0][3]).max()) for h in settled)
    assert drift < 1e-9, drift
    for _, total, _, _ in history:
        scale = np.abs(total[:, :2]).max()
        assert np.abs(total[:, :2].sum(axis=0)).max() <= 1e-13 * max(scale, 1.0)


def test_colliding_bodies_keep_momentum_and_angular_momentum():
    """A spinning disk and a box meeting off-centre with friction, no gravity: their total
    momentum and angular momentum stay to 1e-12 relative (the forces are equal, opposite and on
    one line)."""
    parts = [floor()]
    a = add_body(parts, disk((0.3, 0.25), 0.05, 0.01), 1000.0)
    b = add_body(parts, box((0.45, 0.24), (0.08, 0.06), 0.01), 600.0)
    a.state.v, a.state.omega = np.array([0.6, 0.05]), 3.0
    b.state.v, b.state.omega = np.array([-0.4, 0.0]), -1.0
    bodies = [a, b]
    contacts = Contacts(ContactSettings(restitution=0.7, friction=0.5))

    def momentum():
        return sum(q.mass * q.v for q in bodies)

    def angular():
        return sum(q.mass * (q.x[0] * q.v[1] - q.x[1] * q.v[0]) + q.props.inertia * q.omega for q in bodies)

    p0, l0 = momentum(), angular()
    scale_p = sum(q.mass * np.linalg.norm(q.v) for q in bodies)
    scale_l = sum(q.mass * np.linalg.norm(q.x) * np.linalg.norm(q.v) + q.props.inertia * abs(q.omega) for q in bodies)
    touched = 0
    for _ in range(int(0.2 / DT)):
        found, _ = step(contacts, parts, bodies, g=np.zeros(2))
        touched += any(c.other != 0 for c in found)
    assert touched > 20  # they did collide
    assert np.abs(momentum() - p0).max() < 1e-12 * scale_p
    assert abs(angular() - l0) < 1e-12 * scale_l
    assert a.v[0] < 0.6 and b.v[0] > -0.4


def test_stiffness_does_not_depend_on_the_vertices_touching():
    """A box flat on a floor of 0.01 m and of 0.0025 m cells, and a disk on a face: the contacts
    of a 1 m/s impact without gravity last within 0.75-1.5 times the set 30 steps."""
    def duration(mesh, cell, theta=0.0):
        parts = [floor(cell)]
        b = add_body(parts, mesh, 1000.0)
        b.state.theta, b.state.v = theta, np.array([0.0, -1.0])
        contacts = Contacts(ContactSettings())
        steps = 0
        for _ in range(200):
            found, _ = step(contacts, parts, [b], g=np.zeros(2))
            steps += bool(found and found[0].normal_force > 0.0)
            if b.v[1] > 0 and not found:
                break
        return steps

    R = 0.05
    lengths = [duration(box((0.45, 1e-6), (0.1, 0.05), 0.01), 0.01),
               duration(box((0.45, 1e-6), (0.1, 0.05), 0.01), 0.0025),
               duration(disk((0.5, R * math.cos(FLAT) + 1e-6), R, 0.01), 0.01, FLAT),
               duration(disk((0.5, R * math.cos(FLAT) + 1e-6), R, 0.01), 0.0025, FLAT)]
    assert all(0.75 * 30 <= n <= 1.5 * 30 for n in lengths), lengths


def test_gap_keeps_the_surfaces_apart():
    """With gap = 5 mm a disk settles about gap above the floor and carries its weight."""
    parts = [floor()]
    R, gap = 0.05, 0.005
    bottom = R * math.cos(FLAT)
    b = add_body(parts, disk((0.5, bottom + 0.02), R, 0.01), 1000.0)
    b.state.theta = FLAT
    contacts = Contacts(ContactSettings(gap=gap))
    for _ in range(int(0.6 / DT)):
        _, total = step(contacts, parts, [b])
    clearance = b.x[1] - bottom
    assert 0.9 * gap < clearance < gap
    assert abs(-total[0, 1] / (b.mass * 9.81) - 1.0) < 0.005


def test_explicit_euler_holds_a_damped_contact():
    """Body.advance's explicit Euler (moving with the old velocity) is stable while
    omega dt < 2 zeta: it works at e = 0.5 (the box slides and stops as with the symplectic
    variant) and not at e = 0.9, whose resting contact grows."""
    _, x, vx, _ = slide(0.3, symplectic=False)
    assert abs(vx[-1]) < 1e-6 and abs((x[-1] - x[0]) / (0.5**2 / (2 * 0.3 * 9.81)) - 1.0) < 0.05
    parts = [floor()]
    b = add_body(parts, box((0.45, 0.0), (0.1, 0.05), 0.01), 1000.0, symplectic=False)
    contacts = Contacts(ContactSettings(restitution=0.9))
    for _ in range(int(0.5 / DT)):
        _, total = step(contacts, parts, [b])
    assert abs(-total[0, 1] / (b.mass * 9.81) - 1.0) > 0.1  # not at rest: use the symplectic variant


def roll(mu_r, omega0=3.0, t_end=1.5):
    """A disk of 0.05 m (1000 kg/m^3) resting on a face of the floor, rolling at omega0 without
    slipping (v = -omega0 R): its angular velocity per step, and the body."""
    parts = [floor()]
    R = 0.05
    b = add_body(parts, disk((0.5, R * math.cos(FLAT)), R, 0.01), 1000.0)
    b.state.theta = FLAT
    contacts = Contacts(ContactSettings(restitution=0.5, friction=0.5, rolling=mu_r))
    for _ in range(int(0.1 / DT)):  # settle onto the floor at rest
        step(contacts, parts, [b])
    b.state.omega, b.state.v = omega0, np.array([-omega0 * R, 0.0])
    n = int(t_end / DT)
    omega = np.empty(n)
    for s in range(n):
        step(contacts, parts, [b])
        omega[s] = b.omega
    return omega, b


def test_rolling_resistance_slows_a_rolling_disk_by_its_couple_and_stops_it():
    """Rolling on the floor, the couple mu_r R m g about the contact (R = sqrt(A/pi); Ai et al.
    2011, model C) slows the disk by alpha = mu_r R m g / (I + m R^2) more than it slows rolling
    freely (the polygon loses a little at each vertex: 0.24 rad/s^2 here), within 5 % at the
    default mu_r = 0.02 (measured +3.5 %, the dashpot's share as the couple rebuilds after each
    vertex); the disk stops and rocks back on the rolling spring, and 2 s after stopping turns at
    under 2e-3 rad/s (1e-4 m/s at its rim)."""
    mu_r, omega0 = 0.02, 3.0
    t_end = 3.5

    def deceleration(omega):
        t = DT * np.arange(1, len(omega) + 1)
        rolling = (omega < 0.9 * omega0) & (omega > 0.1 * omega0) & (t < 1.0)
        return -np.polyfit(t[rolling], omega[rolling], 1)[0], t

    omega, b = roll(mu_r, omega0, t_end)
    free, _ = roll(0.0, omega0, 1.0)
    R = math.sqrt(b.props.area / math.pi)
    alpha = mu_r * R * b.mass * 9.81 / (b.props.inertia + b.mass * R * R)
    slowed, t = deceleration(omega)
    loss, _ = deceleration(free)
    assert 0.0 < loss < 0.1 * alpha
    assert abs((slowed - loss) / alpha - 1.0) < 0.05, f"{slowed - loss:.3f} rad/s^2, alpha = {alpha:.3f}"
    assert np.abs(omega[t > omega0 / alpha + 2.0]).max() < 2e-3


def test_the_rolling_couple_keeps_angular_momentum():
    """Two disks rolling into each other on no floor and in no gravity, with rolling resistance:
    the couple on one is minus the couple on the other, so the angular momentum stays to
    1e-12 relative."""
    parts = [floor()]
    a = add_body(parts, disk((0.3, 0.2), 0.05, 0.01), 1000.0)
    b = add_body(parts, disk((0.42, 0.2), 0.05, 0.01), 700.0)
    a.state.v, a.state.omega = np.array([0.5, 0.0]), 4.0
    b.state.v, b.state.omega = np.array([-0.3, 0.0]), -2.0
    bodies = [a, b]
    contacts = Contacts(ContactSettings(restitution=0.5, friction=0.5, rolling=0.1))

    def angular():
        return sum(q.mass * (q.x[0] * q.v[1] - q.x[1] * q.v[0]) + q.props.inertia * q.omega for q in bodies)

    l0 = angular()
    scale = sum(q.mass * np.linalg.norm(q.x) * np.linalg.norm(q.v) + q.props.inertia * abs(q.omega) for q in bodies)
    touched = 0
    for _ in range(int(0.15 / DT)):
        found, _ = step(contacts, parts, bodies, g=np.zeros(2))
        touched += any(c.other != 0 for c in found)
    assert touched > 20
    assert abs(angular() - l0) < 1e-12 * scale


def test_two_held_bodies_do_not_touch_until_one_is_released():
    """Two disks held in place 0.01 m apart, within a gap of 0.03 m, exert no contact on each
    other while both are held (a contact force there would only wait for the release), and the
    set-up check names the pair as starting within the gap. From the first release on they
    touch, and the released disk is pushed away from the held one."""
    parts = [floor()]
    a = add_body(parts, disk((0.3, 0.2), 0.05, 0.01), 1000.0)
    b = add_body(parts, disk((0.41, 0.2), 0.05, 0.01), 1000.0)
    a.release, b.release = 0.01, 0.5
    settings = ContactSettings(gap=0.03)
    contacts = Contacts(settings)
    pairs = starting_contacts(parts, [a, b], settings, DT)
    assert [(body, other) for body, other, _ in pairs] == [(a.name, b.name)]
    assert 0.0 < pairs[0][2] < 0.03
    t = 0.0
    while t < a.release - 0.5 * DT:
        for body in (a, b):
            body.hold(t)
        found, _ = step(contacts, parts, [a, b], g=np.zeros(2))
        assert not found
        t += DT
    for body in (a, b):
        body.hold(t)
    found, _ = step(contacts, parts, [a, b], g=np.zeros(2))
    assert [(c.body, c.other) for c in found] == [(a.part, b.part)]
    assert found[0].force[0] < 0.0 and a.v[0] < 0.0 and b.v[0] == 0.0
