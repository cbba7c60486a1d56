"""Walls and bodies as finite-element meshes: quadrature, surface, ghosts (23)-(24), wall operators (18)-(22), keep-out."""
