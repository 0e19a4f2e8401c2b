"""Study scripts: convergence, reproduction of the paper, sweeps."""
