"""The pressure Poisson system (4): its assembly and its solvers."""
