"""Section III on the simulated arm: the identification experiments (Drake), the model the grey-box
fit evaluates, the pipeline from a data folder to the identified model, the options of the
commands, the figures."""
