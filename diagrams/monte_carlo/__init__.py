"""Section V: the Monte Carlo comparison over uncertain parameter sets (Table II, eqs (28)-(31); the
time-domain study of Figs 11-12) and its figures."""
