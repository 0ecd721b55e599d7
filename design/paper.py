"""Every number quoted from Makarov et al. (IEEE TCST 2016), in one place.

The code compares with these (reports, the ``design`` and ``simulate`` tables, tests); nothing
here drives a design. The default arm's elastic parameters are the paper's identified values
too; they live in :func:`systems.arm_parameters.assist_arm` (``systems`` never imports
``design``), and a test checks that they equal :data:`ELASTIC`.
"""

from __future__ import annotations

SAMPLE_TIME = 0.004
"""Section IV-B: the controllers run at 250 Hz, Ts = 4 ms (s); the default of every sample time."""

ANTICIPATION = 7
"""Section IV-B1: the anticipation horizon Na = 7 samples (28 ms), the default of every Na."""

MAX_ANTICIPATION = 64
"""Largest Na a design accepts (not from the paper): the preview plant carries Na all-pass states
and the full H_ff grows with Na (27 -> 36 states from Na = 7 to 15, docs/design.md); 64 samples
is 0.256 s at 4 ms, beyond every trade-off measured. Larger values are refused before any work
(Na = 100000 once tried to allocate 74.5 GiB)."""

TABLE_I = (
    {"phase_margin_deg": 71.3, "crossover_hz": 26.7, "gain_margin_db": 8.37, "delay_margin_samples": 1.9,
     "max_sensitivity_db": 4.89, "max_complementary_db": 0.0},
    {"phase_margin_deg": 65.9, "crossover_hz": 31.7, "gain_margin_db": 9.09, "delay_margin_samples": 1.5,
     "max_sensitivity_db": 4.96, "max_complementary_db": 0.20},
)
"""Table I: margins of the discretized H_fb on the nominal model, joints 1 and 2 (deg, Hz, dB,
samples, dB, dB)."""

GAMMA_DISCRETE = (2.25, 2.79)
"""Section IV-B1: gamma of the feedback problem after discretization, joints 1 and 2."""

ORDERS = {"feedback": (12, 8), "feedforward": (30, 12)}
"""Section IV-B1: synthesis order -> reduced order of H_fb and H_ff."""

ELASTIC = {"stiffness": (699.7, 645.0), "link_friction": (1.79, 0.42), "motor_friction": (41.44, 5.41)}
"""Section III-C: the identified K (N m/rad), F_v and F_vm (N m s/rad) of the ASSIST arm."""

TABLE_II = {
    "inversion_based": {"S_max_db": 12.35, "T_max_db": 20.08},
    "preview_hinf": {"S_max_db": 7.02, "T_max_db": 8.46},
}
"""Table II: worst sigma_max of S and T over the uncertain sets, dB."""

UNMODELED_PAYLOAD_KG = 1.0
"""Section IV-B2: the unmodeled tip payload of experiments 1 and 2 (Figs. 8 and 9), kg."""

UNCERTAINTY = {"rigid": 0.10, "flexible": 0.30, "payload_kg": (0.0, 3.0)}
"""Section V-A: the uncertain parameter sets, relative half-ranges of the rigid-body and the
flexible (K, F_v, F_vm) parameters, and the tip payload range, kg (the sampler of
:mod:`systems.uncertain_parameters` uses the same values; a test checks it)."""
