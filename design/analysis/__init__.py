"""Analysis of linear models and loops: margins (Table I), the spec and its verification, tracking
errors, modes, frequency responses."""
