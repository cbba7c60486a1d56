"""Contact through the case files: the dry examples (no fluid) bounce, slide and stack as a
spring-dashpot with Coulomb friction should, read back from bodies.csv, contacts.csv and
walls.csv. (The contact model alone is tested in test_contact.py.)"""

import numpy as np
import pytest

import igcbsph

G = 9.8  # the examples' gravity


def run_example(tmp_path, name, **overrides):
    """The example run to its end in tmp_path: its results, case, the masses of its bodies and
    the model as the run left it."""
    case = igcbsph.load_case(igcbsph.example(name), overrides)
    sim = igcbsph.Simulation(case, out=tmp_path, quiet=True)
    assert sim.run().status == "completed"
    masses = {b.name: b.mass for b in sim.model.dynamic_bodies}
    return igcbsph.read_results(tmp_path), case, masses, sim.model


def last(table, column, seconds):
    """The column's values over the last `seconds` of the run."""
    values = getattr(table, column)
    return values[table.time > table.time[-1] - seconds]


@pytest.mark.parametrize("e, end", [(0.5, 2.0), pytest.param(0.9, 4.0, marks=pytest.mark.slow)])
def test_a_dropped_disk_rebounds_to_e2_h0_and_comes_to_rest_carried_by_the_floor(tmp_path, e, end):
    """dry_bounce: the disk's lowest point falls h0 = 0.1 m to the height where contact begins.
    The first rebound rises to e^2 h0 within 5 % (the issue's bound; the weight acting during the
    30-step contact takes a little of the rebound speed: measured 0.967 at e = 0.5, 1.000 at
    0.9). At rest (the last 0.2 s): |v| < 1e-5 m/s (measured 6e-10 at e = 0.5, and 2.3e-6 at 0.9,
    where the lightly damped contact still rings), and the contact force on the disk and the
    floor's load are m g within 0.5 % (measured: to 1e-9)."""
    res, case, mass, _ = run_example(tmp_path, "dry_bounce.toml", **{"contact.restitution": e, "time.end": end})
    disk, floor = res.bodies["disk"], res.walls["tank"]
    contact = res.contacts["disk / tank"]
    y_start = case.body[0].mesh.center[1]
    onset = contact.step[0]
    y_on = disk.y[disk.step == onset - 1][0]  # the centroid's height as contact begins
    h0 = y_start - y_on
    assert abs(h0 - 0.1) < 0.002
    breaks = np.flatnonzero(np.diff(contact.step) > 1)
    assert len(breaks) >= 2, "the disk did not bounce twice"
    in_air = (disk.step > contact.step[breaks[0]]) & (disk.step < contact.step[breaks[0] + 1])
    h1 = disk.y[in_air].max() - y_on
    assert abs(h1 / (e * e * h0) - 1.0) < 0.05, f"rebound {h1:.4f} m, e^2 h0 = {e * e * h0:.4f} m"
    weight = mass["disk"] * G
    speed = np.hypot(last(disk, "vx", 0.2), last(disk, "vy", 0.2))
    assert speed.max() < 1e-5
    assert np.abs(last(contact, "fy", 0.2) / weight - 1.0).max() < 0.005
    assert np.abs(-last(floor, "fy", 0.2) / weight - 1.0).max() < 0.005


def test_a_sliding_box_slows_at_mu_g_stops_and_stays(tmp_path):
    """dry_friction: a box launched at 1 m/s along the floor with mu = 0.3. While it slides (0.9 to
    0.1 m/s) its speed falls at mu g within 5 % (measured: 1e-3), the friction on it is mu m g on
    average (it follows the normal force, which rings for a while after the box lands);
    it stops after v0^2 / (2 mu g) within 5 %, and over the last 0.1 s it moves less than 1e-6 m."""
    res, case, mass, _ = run_example(tmp_path, "dry_friction.toml")
    box = res.bodies["box"]
    mu, v0 = case.contact.friction, case.body[0].velocity[0]
    sliding = (box.vx < 0.9 * v0) & (box.vx > 0.1 * v0)
    slope = np.polyfit(box.time[sliding], box.vx[sliding], 1)[0]
    assert abs(-slope / (mu * G) - 1.0) < 0.05, f"deceleration {-slope:.4f} m/s^2, mu g = {mu * G:.4f}"
    contact = res.contacts["box / tank"]
    on = np.isin(contact.step, box.step[sliding])
    assert abs(-contact.fx[on].mean() / (mu * mass["box"] * G) - 1.0) < 0.05
    x0 = case.body[0].mesh.lower[0] + 0.5 * case.body[0].mesh.size[0]
    distance = box.x[-1] - x0
    assert abs(distance / (v0 * v0 / (2 * mu * G)) - 1.0) < 0.05
    assert np.ptp(last(box, "x", 0.1)) < 1e-6 and np.abs(last(box, "vx", 0.1)).max() < 1e-6


def test_a_stack_of_two_boxes_carries_m_g_and_2_m_g_without_drift(tmp_path):
    """dry_stack: at rest (after 1 s) the upper box presses m g on the lower one and the floor
    carries 2 m g, each within 0.5 % at every step (measured: to 1e-9), and from 1 s to 3 s
    neither box moves by more than 1e-7 m."""
    res, _, mass, _ = run_example(tmp_path, "dry_stack.toml")
    weight = mass["upper"] * G
    assert mass["lower"] == pytest.approx(mass["upper"])
    settled = 2.0
    floor = last(res.contacts["lower / tank"], "fy", settled)
    between = last(res.contacts["lower / upper"], "fy", settled)  # on the lower box, from the upper
    assert np.abs(floor / (2 * weight) - 1.0).max() < 0.005
    assert np.abs(-between / weight - 1.0).max() < 0.005
    assert np.abs(-last(res.walls["tank"], "fy", settled) / (2 * weight) - 1.0).max() < 0.005
    for name in ("lower", "upper"):
        b = res.bodies[name]
        assert max(np.ptp(last(b, "x", settled)), np.ptp(last(b, "y", settled))) < 1e-7, name


