"""Section III end to end: data folder -> FRF -> grey-box fit -> Delta_G, W_Delta -> IdentifiedModel.

:func:`identify_from_folder` reads only the files, so simulated and measured experiments take
the same path; :func:`run_identification` simulates the campaign on the built-in (or any) arm,
writes the data folder and then calls it. The configuration listed first in the manifest is the
nominal one (G_0); with the default :attr:`diagrams.scenario.Scenario.configurations` that is q = (0, 0).

The W_Delta written into the model is the one every design uses: the bound of the spread of the
grey-box models fitted per configuration (:func:`diagrams.design_inputs.parametric_design_inputs`),
raised where the noise-subtracted FRF deviation exceeds it
(:func:`design.identification.uncertainty.raise_bound`).
The Section III-D bound of the raw FRF deviation is kept as a diagnostic (``w_delta_frf``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from design.analysis.lti import freqresp
from design.analysis.modal import elastic_modes_hz
from design.identification.checks import (
    FIT_RESIDUAL_LIMIT,
    FitResidualError,
    check_distinct_realizations,
    check_identification_loop,
    check_noise_estimate,
    fit_residual,
)
from design.identification.data import MANIFEST, complete_realizations, read_data_folder
from design.identification.excitation import ExcitationPlan
from design.identification.frf import frf_from_experiments
from design.identification.greybox import fit_configurations, fit_flexible
from design.identification.model import W_DELTA_SOURCE, IdentifiedModel
from design.identification.uncertainty import (
    FALSE_ALARM,
    SPREAD_FLOOR,
    additive_uncertainty,
    band_maxima,
    coverage_factor,
    fit_w_delta,
    hold_gain,
    noise_subtracted_deviation,
    raise_bound,
)
from diagrams.design_inputs import parametric_design_inputs
from diagrams.identification.experiments import Campaign, MeasurementNoise, record_campaign
from diagrams.identification.model import CompensatedArmModel, elastic_vector
from diagrams.parallel import submit
from diagrams.scenario import Scenario
from systems.arm_parameters import ArmParameters, assist_arm


def identify_from_folder(folder, rigid: ArmParameters | None = None, *, initial_guess=None,
                         weighting: str = "inverse-sigma", max_order: int = 4,
                         min_realizations: int = 2, noise_coverage: float | None = None,
                         executor=None) -> IdentifiedModel:
    """Identify the model from a data folder (see :mod:`design.identification.data`).

    Parameters
    ----------
    folder : path
        Data folder.
    rigid : ArmParameters, optional
        The rigid model held fixed (default: the built-in arm); its K, F_v, F_vm are the fit's
        starting point unless ``initial_guess`` is given.
    initial_guess : array_like, shape (3n,), optional
        Starting [K, F_v, F_vm].
    weighting : str
        W_k of eq (16), see :func:`design.identification.greybox.log_magnitude_weights`.
    max_order : int
        Largest order of each element of the Section III-D bound ``w_delta_frf`` and of the factor
        that raises the parametric bound where the FRF needs it.
    min_realizations : int
        Fewest realizations per experiment the reader accepts (N_e of eqs (13)-(14)).
    noise_coverage : float, optional
        c of Delta_FRF = max_i max(0, |G_0 - G_hat_i| - c sigma_i) (default:
        :func:`design.identification.uncertainty.coverage_factor` of each configuration's N_e, 3.07 for 6).
    executor : concurrent.futures.Executor, optional
        Runs the independent fits (one grey-box fit per configuration but the first, one raise of
        the design bound per element) side by side, e.g. a process pool, while this process fits
        the first configuration and the diagnostic W_Delta; the model is the same as without it.

    Returns
    -------
    IdentifiedModel
        With ``w_delta`` the design's bound (``metadata["w_delta_source"]``); the metadata also
        hold the ratios of Delta_FRF to the parametric spread and to its bound per band
        (``frf_bands_hz``, ``frf_to_spread``, ``frf_to_w_parametric``, [band][a][b]).
    """
    rigid = assist_arm() if rigid is None else rigid
    if not isinstance(rigid, ArmParameters):
        raise TypeError(f"rigid must be ArmParameters, got {type(rigid).__name__}")
    data = _read_measurements(folder, rigid, min_realizations)
    man = data.manifest
    n = rigid.n
    configs = data.configurations()
    check_distinct_realizations(data)
    check_identification_loop(data)
    estimates = _configuration_frfs(data, configs, n)
    agreement = [check_noise_estimate(e, q, complete_realizations(data, q), Path(folder) / MANIFEST)
                 for e, q in zip(estimates, configs, strict=True)]
    freqs = estimates[0].frequencies
    p0 = elastic_vector(rigid) if initial_guess is None else np.asarray(initial_guess, dtype=float)
    model = CompensatedArmModel(rigid, freqs, man.sample_time)
    fits = _fit_configurations(executor, model, estimates, configs, p0, weighting)
    nominal = fits[0]
    G0_lines = model(nominal.parameters, configs[0])
    residual = fit_residual([G0_lines] + [model(f.parameters, f.configuration) for f in fits[1:]], estimates)
    _check_fit_residual(data, configs, residual)
    frf = np.stack([e.G for e in estimates])
    sigma = np.stack([e.sigma for e in estimates])
    # Section III-D, kept as a diagnostic
    delta = additive_uncertainty(G0_lines, frf)
    resonances = np.array([elastic_modes_hz(model.continuous(f.parameters, f.configuration), n)
                           for f in fits])
    config_params = np.stack([np.stack(f.split()) for f in fits])
    w_fits: list = []

    def diagnostic():  # here, while the workers raise the design bound (the longer fits)
        w_fits.extend([submit(None, _fit_w_delta_element, freqs, delta, a, b, max_order)
                       for b in range(n)] for a in range(n))

    bound = _design_bound(rigid, configs, config_params, G0_lines, frf, sigma, estimates, man.sample_time,
                          noise_coverage, max_order, executor, meanwhile=diagnostic)
    w_fits = [[w.result() for w in row] for row in w_fits]
    K, Fv, Fvm = nominal.split()
    sK, sFv, sFvm = nominal.split_errors()
    return IdentifiedModel(
        sample_time=man.sample_time,
        configurations=configs,
        stiffness=K, link_friction=Fv, motor_friction=Fvm,
        stiffness_se=sK, link_friction_se=sFv, motor_friction_se=sFvm,
        frequencies=freqs, frf=frf, sigma=sigma, delta_g_frf=delta,
        w_delta_frf=[[w.tf for w in row] for row in w_fits],
        G0=model.continuous(nominal.parameters, configs[0]),
        w_delta=bound.w_design,
        spread_frequencies=bound.spread.frequencies_hz,
        delta_g_spread=bound.spread.delta_g,
        delta_g_frf_noise_subtracted=bound.delta_net,
        resonance_range_hz=np.column_stack([resonances.min(axis=0), resonances.max(axis=0)]),
        configuration_parameters=config_params,
        configuration_standard_errors=np.stack([np.stack(f.split_errors()) for f in fits]),
        metadata={**_metadata(folder, weighting, p0, rigid, fits, bound, noise_coverage, w_fits,
                              len(estimates[0].blocks)),
                  "fit_residual": residual.per_configuration, "fit_residual_limit": FIT_RESIDUAL_LIMIT,
                  "realization_agreement_min": [a if np.isfinite(a) else None for a in agreement]},
    )


def _check_fit_residual(data, configs, residual) -> None:
    """:class:`design.identification.checks.FitResidualError` naming the residual, its
    configuration and the worst-fitted file when the residual exceeds its limit."""
    if residual.value <= FIT_RESIDUAL_LIMIT:
        return
    q = tuple(configs[residual.worst_configuration].tolist())
    worst = next(e.info.file for e in data.experiments if e.info.configuration == q
                 and e.info.realization == residual.worst_realization
                 and e.info.excited_joint == residual.worst_joint)
    raise FitResidualError(
        f"{data.folder}: the fitted K, F_v, F_vm do not reproduce the measured FRF within its variance: "
        f"weighted residual {residual.value:.3g} at configuration {list(q)} (at most {FIT_RESIDUAL_LIMIT:g}; "
        f"0.45 for a model within the noise); worst fitted file {data.folder / worst}")


def _fit_configurations(executor, model, estimates, configs, p0, weighting: str) -> list:
    """:func:`design.identification.greybox.fit_configurations`, one fit per task on ``executor``
    but the first, which runs here meanwhile."""
    pairs = [(e.G, e.sigma) for e in estimates]
    if executor is None:
        return fit_configurations(model, pairs, configs, p0, weighting=weighting)
    configurations = np.atleast_2d(np.asarray(configs, dtype=float))  # as fit_configurations has it
    if len(pairs) != configurations.shape[0]:
        raise ValueError(f"{len(pairs)} estimates for {configurations.shape[0]} configurations")
    tasks = list(zip(pairs, configurations, strict=True))
    futures = [submit(executor, fit_flexible, model, G, s, q, p0, weighting=weighting)
               for (G, s), q in tasks[1:]]
    (G, s), q = tasks[0]  # the first here, meanwhile
    return [fit_flexible(model, G, s, q, p0, weighting=weighting)] + [f.result() for f in futures]


def _imported() -> None:
    """Nothing: a task whose unpickling imports this module (and python-control) in a worker."""


def _fit_w_delta_element(freqs, delta, a: int, b: int, max_order: int):
    # the element is sliced here, so that a worker process sees the same strided view
    return fit_w_delta(freqs, delta[:, a, b], max_order=max_order)


def _raise_element(w, grid_hz, freqs, delta_net_c, a: int, b: int, max_order: int):
    return raise_bound(w, grid_hz, freqs, delta_net_c[:, a, b], max_order=max_order)


def _read_measurements(folder, rigid: ArmParameters, min_realizations: int):
    """The data folder, refused unless it holds measurements of an arm with ``rigid``'s joints."""
    data = read_data_folder(folder, min_realizations=min_realizations)
    man = data.manifest
    if man.content != "measurements":
        raise ValueError(f"{Path(folder) / 'manifest.json'}: content is {man.content!r}; identification "
                         f"needs measured t,r,u,theta files (play the references and log them)")
    if man.n_joints != rigid.n:
        raise ValueError(f"{Path(folder) / 'manifest.json'}: n_joints = {man.n_joints}, the rigid model "
                         f"has {rigid.n} joints")
    return data


def _configuration_frfs(data, configs, n: int) -> list:
    """The FRF estimate (with its variance) of each configuration, all at the nominal one's lines."""
    man = data.manifest
    estimates = []
    for cfg in configs:
        exps = [e for e in data.experiments if e.info.configuration == tuple(cfg)]
        estimates.append(frf_from_experiments(exps, man.period_samples, man.sample_time, n))
    for cfg, est in zip(configs, estimates, strict=True):
        if not np.array_equal(est.lines, estimates[0].lines):
            raise ValueError(f"configuration {list(cfg)} is excited at other lines than the nominal one")
    return estimates


@dataclass(frozen=True)
class _DesignBound:
    """The design's W_Delta and the quantities it was built from."""

    spread: object
    """The parametric spread (:func:`diagrams.design_inputs.parametric_design_inputs`)."""
    coverage: list
    """c of Delta_FRF per configuration."""
    delta_net: np.ndarray
    """Delta_FRF, the noise-subtracted FRF deviation."""
    raised: list
    """(bound, raise factor) per element, [a][b]."""
    w_design: list
    """W_Delta per element, [a][b]."""
    ratios: dict
    """Delta_FRF over the parametric spread and over its bound, per band (:func:`_frf_to_parametric`)."""


def _design_bound(rigid, configs, config_params, G0_lines, frf, sigma, estimates, sample_time: float,
                  noise_coverage, max_order: int, executor=None, meanwhile=None) -> _DesignBound:
    """The design's W_Delta: parametric spread, raised where the noise-subtracted FRF deviation needs it.

    The raises run on ``executor`` (default: here); ``meanwhile()``, if given, is called once they
    are submitted, before waiting for them."""
    n = rigid.n
    freqs = estimates[0].frequencies
    spread = parametric_design_inputs(rigid, configs, config_params)
    coverage = ([coverage_factor(len(e.blocks)) for e in estimates] if noise_coverage is None
                else [float(noise_coverage)] * len(estimates))
    delta_net = noise_subtracted_deviation(G0_lines, frf, sigma, coverage)
    delta_net_c = delta_net / hold_gain(freqs, sample_time)[:, None, None]
    raised = [[submit(executor, _raise_element, spread.w_delta[a][b], spread.frequencies_hz, freqs,
                      delta_net_c, a, b, max_order) for b in range(n)] for a in range(n)]
    if meanwhile is not None:
        meanwhile()
    ratios = _frf_to_parametric(freqs, delta_net_c, spread)
    raised = [[r.result() for r in row] for row in raised]
    w_design = [[w for w, _ in row] for row in raised]
    return _DesignBound(spread, coverage, delta_net, raised, w_design, ratios)


def _metadata(folder, weighting: str, p0, rigid: ArmParameters, fits, bound: _DesignBound, noise_coverage,
              w_fits, realizations: int) -> dict:
    """The identified model's ``metadata``: inputs of the fit, its outcome, how W_Delta was built."""
    return {
        "data_folder": str(folder),
        "weighting": weighting,
        "initial_guess": p0.tolist(),
        "rigid_model": rigid.to_dict(),
        "fit_cost": [f.cost for f in fits],
        "fit_success": [f.success for f in fits],
        "w_delta_source": W_DELTA_SOURCE,
        "w_delta_order": [[len(w.poles()) for w in row] for row in bound.w_design],
        "w_delta_raised_by_frf": [[bool(x > 1.0) for _, x in row] for row in bound.raised],
        "w_delta_min_ratio": _min_ratio(bound.w_design, bound.spread),
        "spread_floor": SPREAD_FLOOR,
        "noise_coverage": bound.coverage,
        "noise_false_alarm": FALSE_ALARM if noise_coverage is None else None,
        **bound.ratios,
        "w_delta_frf_order": [[w.order for w in row] for row in w_fits],
        "w_delta_frf_min_ratio": [[w.min_ratio for w in row] for row in w_fits],
        "realizations": realizations,
    }


def _min_ratio(w_design, spread) -> list:
    """min |W_Delta| / max(Delta_par, SPREAD_FLOOR |G_0|) on the spread's grid, per element."""
    f = spread.frequencies_hz
    r0 = np.moveaxis(freqresp(spread.G0, 2 * np.pi * f), 2, 0)
    env = np.maximum(spread.delta_g, SPREAD_FLOOR * np.abs(r0))
    return [[float(np.min(np.abs(np.asarray(w(2j * np.pi * f)).reshape(-1)) / env[:, a, b]))
             for b, w in enumerate(row)] for a, row in enumerate(w_design)]


def _frf_to_parametric(freqs, delta_net_c, spread) -> dict:
    """Max over each band of Delta_FRF / Delta_par and Delta_FRF / |W_par| at the lines.

    ``delta_net_c`` is Delta_FRF referred to the continuous plant (divided by the hold gain);
    Delta_par is floored at ``SPREAD_FLOOR`` |G_0| as in its bound.
    """
    w = 2 * np.pi * freqs
    r0 = np.moveaxis(freqresp(spread.G0, w), 2, 0)
    par = additive_uncertainty(r0, np.stack([np.moveaxis(freqresp(m, w), 2, 0) for m in spread.models]))
    par = np.maximum(par, SPREAD_FLOOR * np.abs(r0))
    n = r0.shape[1]
    w_par = np.stack([[np.abs(np.asarray(spread.w_delta[a][b](1j * w)).reshape(-1)) for b in range(n)]
                      for a in range(n)])
    bands, to_spread = band_maxima(freqs, delta_net_c / par)
    _, to_w = band_maxima(freqs, delta_net_c / np.moveaxis(w_par, 2, 0))
    return {"frf_bands_hz": [list(b) for b in bands], "frf_to_spread": to_spread.tolist(),
            "frf_to_w_parametric": to_w.tolist()}


def run_identification(out_dir, *, plant_params: ArmParameters | None = None,
                       rigid: ArmParameters | None = None, configurations=None,
                       plan: ExcitationPlan | None = None, noise: MeasurementNoise | None = None,
                       n_periods: int = 2, discard_periods: int = 1, seed: int = 0,
                       max_workers: int | None = None, initial_guess=None,
                       weighting: str = "inverse-sigma", max_order: int = 4,
                       progress: bool | None = None, executor=None) -> IdentifiedModel:
    """Simulate the campaign, write the data folder ``out_dir``, read it back and identify.

    Parameters
    ----------
    plant_params : ArmParameters, optional
        The simulated (true) arm (default: built-in).
    rigid : ArmParameters, optional
        Rigid model held fixed in the fit (default: ``plant_params``).
    configurations : array_like, optional
        q_0 per configuration (default: the seven of Section III-C-2, nominal first).
    plan : ExcitationPlan, optional
        Multisine design (default: N_p = 2^12, Ts = 4 ms, 0.5-50 Hz, 6 realizations).
    noise : MeasurementNoise, optional
        Measurement model (default: 2^17 counts/rev, 1e-5 rad white noise).
    seed : int
        Seed of the measurement noise (the phases have the plan's seed).
    progress : bool, optional
        Progress bar of the experiments (default: only when standard error is a terminal).
    executor : concurrent.futures.Executor, optional
        Where the independent fits and the experiment batches but the first run (at most
        ``max_workers`` batches, :func:`~diagrams.identification.experiments.record_campaign`),
        e.g. a pool shared with the rest of a run; its workers import the fits' modules while the
        first batch runs here. Default: a process pool for the campaign, the fits in this process.
    """
    plant_params = assist_arm() if plant_params is None else plant_params
    rigid = plant_params if rigid is None else rigid
    configurations = Scenario().configuration_array if configurations is None else configurations
    plan = ExcitationPlan(n_joints=plant_params.n) if plan is None else plan
    noise = MeasurementNoise() if noise is None else noise
    campaign = Campaign(plant_params, configurations, plan, n_periods, discard_periods, noise, seed)
    if executor is not None:  # the workers import the fits' modules while this process simulates
        for _ in range(max_workers or 1):
            submit(executor, _imported)
    record_campaign(campaign, out_dir, max_workers=max_workers, progress=progress, executor=executor)
    model = identify_from_folder(out_dir, rigid, initial_guess=initial_guess, weighting=weighting,
                                 max_order=max_order, executor=executor)
    meta = dict(model.metadata, noise_seed=seed, phase_seed=plan.seed,
                counts_per_revolution=noise.counts_per_revolution, noise_std_rad=noise.noise_std,
                input_rms=list(plan.input_rms), kp=list(plan.kp), kd=list(plan.kd))
    return IdentifiedModel(**{**model.__dict__, "metadata": meta})
