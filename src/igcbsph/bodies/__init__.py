"""Rigid bodies moved by the fluid: mass properties (33)-(35), motion (31)-(32) and the coupling."""
