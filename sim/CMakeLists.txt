# sim: the simulated asparagus bed (issue 3).
