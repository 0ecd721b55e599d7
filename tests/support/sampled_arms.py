"""Arms the project never saw, identified through the user's own commands.

An arm is drawn from the Section V-A sampler around the built-in arm (rigid parameters +/-10 %,
K, F_v, F_vm +/-30 %, a mounted payload of 0-1 kg). The harness then does what a user with a
real robot does, as subprocesses of the installed command line:

1. ``elastic-hinf experiment --arm arm.json --out data`` with the *true* arm (the simulated robot
   logs the closed-loop identification campaign of Section III);
2. ``elastic-hinf identify data --arm declared.json --out model.json`` with the *declared* arm:
   the true rigid parameters and payload (CAD, the user mounted the payload) but K, F_v, F_vm at
   the catalogue (built-in arm) values, since those are what identify has to find. Declaring the
   true elastic values would start the fit at the answer.

The experiment's rigid compensator (eq (4)) uses the rigid fields and rotor inertias only, which
the declared arm shares with the true one, so the simulated robot compensates with the declared
rigid model, as a real one would. The experiment places the arm at rest with the true K
(theta_0 = q_0 + K^-1 tau_G(q_0)), i.e. the links sit exactly at the manifest's q_0.

Campaign size: the default campaign (7 configurations x 2 joints x 6 realizations x 2 periods
x 4096 samples) takes ~80-100 s per arm on 2 cores. :data:`REDUCED_PLAN` keeps the seven
configurations (the design is verified at every identified one) and the 6 realizations, and
shortens the period 4x: ~28 s of experiment and ~10 s of identify on one core per arm. The
measurements behind it are in tests/diagrams/test_sampled_arms_identification.py.

Everything a run leaves is a JSON/CSV file in its work directory (``arm.json``,
``declared.json``, ``data/``, ``model.json`` and ``run.json`` with the command lines and wall
times).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import diagrams
from design.analysis.modal import elastic_modes_hz
from design.identification.model import IdentifiedModel
from diagrams.loops.compensated_arm import linearize_compensated_arm
from systems.arm_parameters import ArmParameters, assist_arm
from systems.uncertain_parameters import UncertaintyRanges, sample_parameter_set

#: Seed of the acceptance arms and how many of them.
SEED = 2016
N_ARMS = 8

#: Section V-A's ranges with a 0-1 kg payload (the paper's 0-3 kg is the closed-loop test).
RANGES = UncertaintyRanges(payload_kg=(0.0, 1.0))

#: ``elastic-hinf experiment`` options of the default campaign (Section III-C-2).
DEFAULT_PLAN: tuple[str, ...] = ()

#: The reduced campaign: the seven configurations and the paper's 6 realizations x 2 periods, with
#: N_p = 1024 instead of 4096 (4x fewer samples; excited odd lines 0.49 Hz apart instead of 0.12 Hz).
REDUCED_PLAN: tuple[str, ...] = (
    "--configurations", "seven",
    "--realizations", "6",
    "--period-samples", "1024",
    "--periods", "2",
    "--discard-periods", "1",
)

RUN_RECORD = "run.json"


def draw_arm(seed: int, index: int) -> ArmParameters:
    """Arm number ``index`` of the Section V-A sampler seeded with ``seed`` (0-1 kg payload)."""
    return sample_parameter_set(assist_arm(), seed, index, RANGES)


def declared_arm(true_arm: ArmParameters, catalogue: ArmParameters | None = None) -> ArmParameters:
    """What the user declares with ``identify --arm``: ``true_arm``'s rigid parameters and payload,
    the catalogue's (default: built-in arm's) K, F_v, F_vm."""
    cat = assist_arm() if catalogue is None else catalogue
    return true_arm.replace(stiffness=cat.stiffness, link_friction=cat.link_friction,
                            motor_friction=cat.motor_friction)


def cli_command() -> list[str]:
    """The ``elastic-hinf`` command of this interpreter's environment."""
    return [sys.executable, "-m", "diagrams.cli"]


def _cli_env() -> dict:
    """Environment in which the subprocess imports the same project files as this process."""
    env = dict(os.environ)
    root = str(Path(diagrams.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    return env


@dataclass(frozen=True)
class SampledArmRun:
    """One sampled arm taken through ``experiment`` and ``identify``.

    Attributes
    ----------
    seed, index : int
        The sampler's arguments.
    workdir, arm_path, declared_path, data_dir, model_path : Path
        The work directory and the files the commands read and wrote.
    true_arm, declared : ArmParameters
        The simulated arm and the one declared to identify.
    model : IdentifiedModel
        ``model.json`` loaded.
    experiment_seconds, identify_seconds : float
        Wall times of the two commands.
    """

    seed: int
    index: int
    workdir: Path
    arm_path: Path
    declared_path: Path
    data_dir: Path
    model_path: Path
    true_arm: ArmParameters
    declared: ArmParameters
    model: IdentifiedModel
    experiment_seconds: float
    identify_seconds: float

    def relative_errors(self) -> dict[str, np.ndarray]:
        """(identified - true) / true of K, F_v, F_vm at the nominal configuration, per joint."""
        pairs = (("K", self.model.stiffness, self.true_arm.stiffness),
                 ("F_v", self.model.link_friction, self.true_arm.link_friction),
                 ("F_vm", self.model.motor_friction, self.true_arm.motor_friction))
        return {name: np.asarray(est) / np.asarray(true) - 1.0 for name, est, true in pairs}

    def true_resonances_hz(self) -> np.ndarray:
        """(n_config, n) resonances of the true Sigma (compensator: the declared rigid model) at the
        model's configurations, Hz."""
        return np.array([
            elastic_modes_hz(linearize_compensated_arm(self.true_arm, q, estimate=self.declared),
                                  self.true_arm.n)
            for q in self.model.configurations])


def _run(cmd: list[str], cwd: Path, log: Path, accepted: tuple[int, ...] = (0,)) -> tuple[float, int]:
    """Run ``cmd`` in ``cwd`` (its printout to ``log``); (wall time s, exit status), or
    RuntimeError with the printout unless the status is one of ``accepted``."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=_cli_env(), capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    log.write_text(f"$ {' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    if proc.returncode not in accepted:
        raise RuntimeError(f"{' '.join(cmd)} exited with {proc.returncode} after {seconds:.1f} s:\n"
                           f"{proc.stdout[-3000:]}{proc.stderr[-3000:]}")
    return seconds, proc.returncode


def identify_sampled_arm(seed: int, index: int, workdir, *, plan: tuple[str, ...] = REDUCED_PLAN,
                         experiment_workers: int = 1,
                         identify_options: tuple[str, ...] = ()) -> SampledArmRun:
    """Draw arm (seed, index), write arm.json / declared.json in ``workdir``, run ``experiment`` and
    ``identify`` as subprocesses and load the identified model.

    Parameters
    ----------
    plan : tuple of str
        ``experiment`` options (:data:`REDUCED_PLAN`, :data:`DEFAULT_PLAN` or others).
    experiment_workers : int
        ``experiment --workers`` (1 when arms already run in parallel).
    identify_options : tuple of str
        Extra ``identify`` options.
    """
    work = Path(workdir).resolve()
    work.mkdir(parents=True, exist_ok=True)
    true_arm = draw_arm(seed, index)
    declared = declared_arm(true_arm)
    arm_path, declared_path = work / "arm.json", work / "declared.json"
    data_dir, model_path, record_path = work / "data", work / "model.json", work / RUN_RECORD
    experiment = [*cli_command(), "experiment", "--arm", str(arm_path), "--out", str(data_dir), *plan,
                  "--workers", str(experiment_workers)]
    identify = [*cli_command(), "identify", str(data_dir), "--arm", str(declared_path),
                "--out", str(model_path), *identify_options]
    commands = {"arm": true_arm.to_dict(), "declared": declared.to_dict(),
                "experiment": experiment[len(cli_command()):], "identify": identify[len(cli_command()):]}
    true_arm.save(arm_path)
    declared.save(declared_path)
    model_path.unlink(missing_ok=True)
    shutil.rmtree(data_dir, ignore_errors=True)
    t_exp, _ = _run(experiment, work, work / "experiment.log")
    t_id, _ = _run(identify, work, work / "identify.log")
    record_path.write_text(json.dumps({"commands": commands, "experiment_seconds": t_exp,
                                       "identify_seconds": t_id}, indent=2))
    return SampledArmRun(seed=seed, index=index, workdir=work, arm_path=arm_path,
                         declared_path=declared_path, data_dir=data_dir, model_path=model_path,
                         true_arm=true_arm, declared=declared, model=IdentifiedModel.load(model_path),
                         experiment_seconds=t_exp, identify_seconds=t_id)


def identify_sampled_arms(root, *, seed: int = SEED, indices=range(N_ARMS), workers: int = 2,
                          plan: tuple[str, ...] = REDUCED_PLAN, **kwargs) -> list[SampledArmRun]:
    """:func:`identify_sampled_arm` for every index, ``workers`` arms at a time (each arm's
    experiment on one process), in ``root/arm_<seed>_<index>``; results in the order of ``indices``.

    A session-scoped fixture calls this once with a temporary ``root``.
    """
    root = Path(root)
    indices = list(indices)

    def one(k):
        return identify_sampled_arm(seed, k, root / f"arm_{seed}_{k}", plan=plan, **kwargs)

    with ThreadPoolExecutor(max_workers=max(1, int(workers))) as pool:
        return list(pool.map(one, indices))


#: How many of the acceptance arms (the first by index) the suite designs with ``elastic-hinf
#: design``; the environment variable ``ELASTIC_HINF_DESIGN_ARMS`` (1 to N_ARMS) changes it, e.g.
#: to N_ARMS for the thorough acceptance. One design costs 6600-32800 candidates, 60-280 s of a
#: core on the 2-core CI machine (docs/design.md, "Acceptance arms"); 3 arms keep the suite's share
#: at about 6 minutes.
DESIGN_ARMS_DEFAULT = 3

#: The acceptance arms by their measured design time, longest first (candidates in the CI run of
#: 2026-12-22: arm 7 32791, 3 18317, 2 18031, 5 16677, 0 15448, 6 10668, 1 8401, 4 6580); only the
#: order in which the designs start, so that no long one runs alone at the end.
LONGEST_FIRST = (7, 3, 2, 5, 0, 6, 1, 4)


def design_arm_count() -> int:
    """:data:`DESIGN_ARMS_DEFAULT`, or ``ELASTIC_HINF_DESIGN_ARMS`` when set (1 to N_ARMS)."""
    raw = os.environ.get("ELASTIC_HINF_DESIGN_ARMS")
    if raw is None:
        return DESIGN_ARMS_DEFAULT
    try:
        count = int(raw)
    except ValueError:
        raise ValueError(f"ELASTIC_HINF_DESIGN_ARMS must be an integer from 1 to {N_ARMS}, "
                         f"got {raw!r}") from None
    if not 1 <= count <= N_ARMS:
        raise ValueError(f"ELASTIC_HINF_DESIGN_ARMS must be from 1 to {N_ARMS}, got {count}")
    return count


@dataclass(frozen=True)
class SampledArmDesign:
    """``elastic-hinf design MODEL --arm declared.json --out design.json`` of one sampled arm, with
    the default structure and spec (no option changed between arms).

    Attributes
    ----------
    run : SampledArmRun
    status : int
        The command's exit status (0 every target met, 3 a target missed).
    design_path : Path
        The controller file it wrote.
    seconds : float
        Wall time of the command.
    """

    run: SampledArmRun
    status: int
    design_path: Path
    seconds: float


def design_sampled_arm(run: SampledArmRun) -> SampledArmDesign:
    """Run ``elastic-hinf design`` on ``run``'s model with its declared arm (``design.log`` keeps
    the printout). A status other than 0 or 3 (targets missed, file written) raises."""
    from diagrams.commands.design import EXIT_TARGETS_MISSED

    out = run.workdir / "design.json"
    cmd = [*cli_command(), "design", str(run.model_path), "--arm", str(run.declared_path), "--out", str(out)]
    seconds, status = _run(cmd, run.workdir, run.workdir / "design.log", accepted=(0, EXIT_TARGETS_MISSED))
    if not out.exists():
        raise RuntimeError(f"{' '.join(cmd)} exited with {status} and wrote no {out}")
    return SampledArmDesign(run=run, status=status, design_path=out, seconds=seconds)


def design_sampled_arms(runs, count: int | None = None, workers: int = 2) -> list[SampledArmDesign]:
    """:func:`design_sampled_arm` of the first ``count`` (default :func:`design_arm_count`) of
    ``runs``, ``workers`` designs at a time, the longest first (:data:`LONGEST_FIRST`); results in
    the order of ``runs``. A session-scoped fixture calls this once."""
    runs = list(runs)[:design_arm_count() if count is None else int(count)]
    rank = {arm: r for r, arm in enumerate(LONGEST_FIRST)}
    order = sorted(range(len(runs)), key=lambda k: rank.get(runs[k].index, len(rank)))
    with ThreadPoolExecutor(max_workers=max(1, int(workers))) as pool:
        futures = {k: pool.submit(design_sampled_arm, runs[k]) for k in order}
        return [futures[k].result() for k in range(len(runs))]
