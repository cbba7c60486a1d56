"""From the case to a model ready to step: particles, parts, bodies, constants, set-up relaxation."""
