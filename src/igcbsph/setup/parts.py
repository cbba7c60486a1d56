"""The case's [[wall]] and [[body]] tables turned into parts (meshes with their motion) and bodies."""

import numpy as np

from ..bodies.rigid import Body, mass_properties
from ..errors import CaseError
from ..walls import meshes
from ..walls.boundary import drop_covered_faces, make_part


def mesh_of(spec, name, l0, r_e, where):
    """The cells of a [[wall]] or [[body]] mesh table."""
    cell = spec.cell or l0
    if spec.type == "tank":
        # 2 r_e by default: every integration point the fluid reaches is then nearer the inside
        # face than the outside one, so its ghost lies in the fluid
        thickness = spec.thickness or 2.0 * r_e
        if spec.thickness and spec.thickness < r_e:
            raise CaseError(f"{where}.mesh.thickness: {spec.thickness} is thinner than r_e = {r_e:.4g} m")
        return meshes.tank(spec.lower, spec.size, thickness, cell, closed_top=spec.closed_top, name=name)
    if spec.type == "box":
        return meshes.box(spec.lower, spec.size, cell, name=name)
    if spec.type == "disk":
        return meshes.disk(spec.center, spec.radius, cell, name=name)
    if spec.type == "annulus":
        if not 0.0 < spec.inner_radius < spec.radius:
            raise CaseError(f"{where}.mesh.inner_radius: must be in (0, radius)")
        return meshes.annulus(spec.center, spec.inner_radius, spec.radius, cell, name=name)
    if not spec.file:
        raise CaseError(f"{where}.mesh.file: a gmsh mesh needs a file")
    found = meshes.read_gmsh(spec.file, [spec.group] if spec.group else None)
    if len(found) != 1:
        kinds = ", ".join(m.cell_type for m in found)
        raise CaseError(f"{where}.mesh: {spec.file} group '{spec.group}' holds {len(found)} meshes ({kinds}); use one cell type per group")
    return found[0]


def walls_from_config(cfg, l0, r_e):
    parts = []
    for k, wall in enumerate(cfg.wall):
        where = f"wall[{k}] ({wall.name})"
        mesh = mesh_of(wall.mesh, wall.name, l0, r_e, where)
        parts.append(
            make_part(wall.name, mesh, wall.condition == "no-slip", wall.integration_points, wall.reference,
                      wall.motion, wall.motion.surface_velocity, r_e, where,
                      periodic_cut=(cfg.domain.lower, cfg.domain.upper, cfg.domain.periodic))
        )
    drop_covered_faces(parts, l0)
    return parts


def bodies_from_config(cfg, l0, r_e, first_part):
    """Parts and dynamic states of the [[body]] tables; mass properties from (33)-(35)."""
    parts, bodies = [], []
    for k, spec in enumerate(cfg.body):
        where = f"body[{k}] ({spec.name})"
        if spec.mesh.type in ("tank", "annulus"):
            raise CaseError(f"{where}.mesh.type: a body is a disk, a box or a gmsh mesh, not a {spec.mesh.type}")
        mesh = meshes.check_cells(mesh_of(spec.mesh, spec.name, l0, r_e, where))
        props = mass_properties(mesh, spec.integration_points, spec.density)
        motion = spec.motion if spec.prescribed else None
        parts.append(
            make_part(spec.name, mesh, spec.condition == "no-slip", spec.integration_points, props.centroid,
                      motion, (0.0, 0.0), r_e, where, periodic_cut=None)
        )
        free = np.array([d not in spec.fixed for d in ("x", "y", "theta")])
        state = parts[-1].state
        state.v = np.array(spec.velocity, dtype=np.float64) * free[:2]
        state.omega = spec.omega * free[2]
        body = Body(spec.name, first_part + k, spec.density, props, free, cfg.coupling.integrator == "symplectic",
                    state, prescribed=spec.prescribed, release=spec.release)
        bodies.append(body)
    return parts, bodies
