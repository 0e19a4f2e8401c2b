"""Study scripts: the paper's figures, convergence, sweeps, trade-offs, design searches;
``python -m studies.report`` lists them."""
