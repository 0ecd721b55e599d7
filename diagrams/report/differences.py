"""The report's list of where the run differs from the paper, and why."""

from __future__ import annotations

from pathlib import Path

from design.analysis.margins import TARGETS, meets_targets
from diagrams.experiments import payload_targets, versus_inversion
from diagrams.load_drop_tradeoff import summary as tradeoff_summary
from diagrams.monte_carlo.studies import PAPER_TABLE_II
from diagrams.report.tables import fmt


def differences_section(r, figs: Path, tabs: Path) -> list[str]:
    """Where we differ from the paper, and why: one bullet per measured difference."""
    L = ["## Where we differ from the paper, and why", ""]
    L += _table_i_margins(r)
    L += _load_drop_settling(r)
    L += _payload_impact(r)
    L += _versus_inversion_misses(r)
    L += _table_ii_preview(r)
    L += _output_step_sets(r)
    L += _uncertain_sets_targets(r)
    L += _identification_bound()
    L += _table_ii_inversion(r)
    return L + [""]


def _table_i_margins(r) -> list[str]:
    """Per joint, the Table I targets the structured H_fb misses."""
    L = []
    for i, j in enumerate(r.design.joints):
        missed = [
            f"{k} = {fmt(getattr(j.margins, k))} (target {TARGETS[k][0]} {TARGETS[k][1]})"
            for k, ok in meets_targets(j.margins).items()
            if not ok
        ]
        L += [
            f"- Table I, joint {i + 1}: "
            + (
                "every margin target met."
                if not missed
                else "missed " + "; ".join(missed) + ": the structured search ends at the frontier of "
                "the default spec, whose link-mode decay, |T_y| and settling goals pull against each other "
                "at a 20 Hz crossover (docs/design.md, 'Structured H_fb')."
            )
        ]
    return L


def _load_drop_settling(r) -> list[str]:
    """Fig. 9: a load drop that does not settle within 1 s, and what a higher decay bound costs."""
    ld_p = r.load_drop[("preview_hinf", 0.0)].settling_time
    p1 = r.scenario.experiments.payload
    ld_p1 = r.load_drop[("preview_hinf", p1)].settling_time
    if not max(ld_p, ld_p1) > 1.0:  # "not >": a NaN adds no bullet
        return []
    spec = r.scenario.spec  # the spec reproduce designs to
    return [
        f"- Fig. 9: the load drop settles (5 %) in {ld_p:.2f} s (nominal) and {ld_p1:.2f} s "
        f"({p1:g} kg kept on), not within 1 s, although the motor-side step rejection of the nominal "
        "loop settles in " + ", ".join(f"{t:.2f}" for t in r.verification.settling_time_s) + " s: the "
        "tip's link mode, the transmission zero of the 2x2 G that a stiff motor loop pins the "
        "pole to, decays at about 1.25 1/s nominal and 0.57 1/s with 1 kg (docs/design.md). The "
        f"design's slowest MIMO pole decays at {min(r.verification.min_decay_rate):.2f} 1/s (the spec: "
        f"at least {spec.min_decay_rate:g} 1/s, {spec.soft_decay_rate:g} 1/s sought as a soft goal once "
        "every other target is met); a higher bound makes the load drop faster at a price in margins: "
        + ("; ".join(tradeoff_summary(r.tradeoff)) + " (the trade-off table above)." if r.tradeoff else
           "`elastic-hinf reproduce --tradeoff` measures it.")
    ]


def _payload_impact(r) -> list[str]:
    """Fig. 8: the 1 kg payload's effect on the preview controller's error, and its cause."""
    tr = r.tracking
    p1 = r.scenario.experiments.payload
    targets = payload_targets(tr[("preview_hinf", 0.0)], tr[("preview_hinf", p1)],
                              tr[("inversion_based", p1)])
    if not max(targets.payload_ratio) > 1.3:
        return []
    ratios = " and ".join(f"{x:.1f}x (joint {i + 1})" for i, x in enumerate(targets.payload_ratio))
    why = ("The error is dominated by the coupling between the joints, which the per-joint SISO designs "
           "do not model (the uncompensated friction of eq (4) leaves G coupled below 2 Hz; "
           "docs/closed_loops.md)." if r.design.coupled is None else
           "The coupled H_ff removes the coupling error of the nominal arm (the ratio is large because "
           "the nominal error is small); the payload's model error reaches e through S_y of the "
           "feedback, which no feedforward changes, and it is as large with the per-joint H_ff "
           "(docs/design.md, 'Coupled preview H_ff').")
    return [f"- Fig. 8: the {p1:g} kg payload raises the preview controller's max |e| by {ratios}, where the "
            f"paper reports a very limited impact. {why}"]


def _versus_inversion_misses(r) -> list[str]:
    """Experiment 1: the cases where the preview loop's error exceeds its bound relative to the
    inversion-based loop's."""
    tr = r.tracking
    ex = r.scenario.experiments
    missed = ([row for row in versus_inversion(tr, experiments=ex) if not row[6]]
              if ("inversion_based", 0.0) in tr else [])
    if not missed:
        return []
    return ["- Experiment 1 against the inversion-based loop (table above): "
            + "; ".join(f"{case}, {part} part, joint {j}: {x:.2f}x (target <= {b:g}x)"
                        for case, _, part, j, x, b, _ in missed)
            + ". A payload is a model error only the feedback sees: the inversion-based PID rejects "
            "torque disturbances better at 0.2-2 Hz, at the price of its Table II peaks. "
            + _loop_gain(r) + S_Y_LIMIT + " A nominal "
            "miss on the low part is a linear error of the design (the second-order one is removed "
            "by the remainder feedforward; docs/design.md, 'Nonlinear remainder feedforward')."]


def _loop_gain(r) -> str:
    """This run's |S_jj| of both nominal loops at experiment 1's frequencies
    (:mod:`diagrams.tracking_sensitivity`) and the PID's Table I figures that go with them."""
    from diagrams.tracking_sensitivity import tracking_sensitivity

    freqs = [seg.frequency_hz for seg in r.scenario.experiments.tracking.segments]
    ts = tracking_sensitivity(r.design.law, r.model.G0, r.pid, r.estimate, freqs,
                              q0=tuple(r.model.configurations[0]))  # where G0 was linearized
    at = "; ".join(f"at {f:g} Hz {' / '.join(f'{x:.2f}x' for x in row)}"
                   for f, row in zip(ts.frequencies_hz, ts.ratio, strict=True))
    pm = " / ".join(f"{m.phase_margin_deg:.1f}" for m in r.pid_margins)
    ty = " / ".join(f"{m.max_complementary_db:.2f}" for m in r.pid_margins)
    dm = " / ".join(f"{m.disk_margin:.2f}" for m in r.pid_margins)
    spec = r.scenario.spec
    return (f"Measured on this run's nominal MIMO loops (diagrams/tracking_sensitivity.py), the preview "
            f"loop's |S_jj| over the inversion-based loop's, joint 1 / 2: {at}; the PID has that loop gain "
            f"with PM {pm} deg, |T_y| {ty} dB and disk margin {dm} (Table I rows above), where H_fb is "
            f"held to PM >= {spec.phase_margin_deg:g} deg, |T_y| <= {spec.max_complementary_db:g} dB and a "
            f"disk margin of {spec.disk_margin:g}. ")


S_Y_LIMIT = ("The payload errors follow the H_fb's loop gain at 0.2-2 Hz: measured on the quick run's "
             "model, 0.7x on the high part needs about 3x the integral corner (7 dB less |S_jj| at "
             "2 Hz), which breaks Table I's |T_y| <= 0.5 dB (1.77 dB) and PM >= 65 deg (58.7 deg), "
             "and a search with that sensitivity as a further goal found no design that meets it "
             "and the spec (docs/design.md, 'What the coupled H_ff does not fix').")
"""Why the payload and uncertain-set targets are out of reach of an H_fb that meets Table I."""

UNCERTAIN_SET_TARGETS = {"high": ("max_abs_error_worst", "worst", 0.7),
                         "low": ("max_abs_error_median", "median", 1.5)}
"""The Figs 11-12 targets against the inversion-based loop: part -> (statistic, its name, bound)."""


def _uncertain_sets_targets(r) -> list[str]:
    """Figs 11-12: the preview loop's worst high-part and median low-part max |e| over the
    uncertain sets against the inversion-based loop's, where they miss their bounds."""
    summary = r.time_summary
    if not ("preview_hinf" in summary and "inversion_based" in summary):
        return []
    missed = []
    for part, (stat, name, bound) in UNCERTAIN_SET_TARGETS.items():
        pre = summary["preview_hinf"]["tracking"].get(part, {}).get(stat)
        inv = summary["inversion_based"]["tracking"].get(part, {}).get(stat)
        if pre is None or inv is None:
            continue
        ratios = [p / i for p, i in zip(pre, inv, strict=True)]
        if max(ratios) > bound:
            missed.append(f"{part} part {name} max |e| " + " / ".join(f"{x:.2f}x" for x in ratios)
                          + f" (joint 1 / 2; target <= {bound:g}x)")
    if not missed:
        return []
    sets = summary["preview_hinf"]["step_settling_s"]["sets"]
    return [f"- Figs 11-12 over the {sets} uncertain sets, preview against inversion-based: "
            + "; ".join(missed) + ". Each set's error is its payload's and parameters' model error "
            "seen through S_y, as for the payload of experiment 1. " + S_Y_LIMIT]


def _table_ii_preview(r) -> list[str]:
    """Table II: preview peaks above the paper's, and the payload of the worst set."""
    pre = r.table2.rows["preview_hinf"]
    pre_s, pre_t = pre["S_max_db"]["worst"], pre["T_max_db"]["worst"]
    pp = PAPER_TABLE_II["preview_hinf"]
    pairs = [(res, m) for res, m in zip(r.sensitivity_results, r.frequency_payloads, strict=False)
             if res is not None]
    if not ((pre_s > pp["S_max_db"] or pre_t > pp["T_max_db"]) and pairs):
        return []
    worst = max(pairs, key=lambda e: e[0].s2_peak_db)
    light = [res for res, m in pairs if m <= 1.0]
    tail = "" if not light else (
        f"; over the {len(light)} sets with at most 1 kg the worst is "
        f"{max(x.s2_peak_db for x in light):.1f} / {max(x.t2_peak_db for x in light):.1f} dB")
    paper = "" if r.table2_paper_route is None else _paper_route_peaks(r.table2_paper_route)
    return [f"- Table II: the preview loop's worst |S|max / |T|max ({pre_s:.1f} / {pre_t:.1f} dB) exceed "
            f"the paper's {pp['S_max_db']} / {pp['T_max_db']} dB. The worst set carries {worst[1]:.2f} kg"
            f"{tail}. " + _spread_coverage(r) + paper]


def _spread_coverage(r) -> str:
    """What the run's spec covers of the Section V-A spread, for the Table II and Fig. 12 bullets."""
    spec = r.scenario.spec
    if spec.has_spread:
        return (f"This run's spec has the spread item on (Table II's bounds on corner models up to "
                f"{spec.payload_kg:g} kg and K, F_v, F_vm +/-{100 * spec.parameter_spread:g} %, in the "
                "search and the verification); this miss is on the random sets, which its corner "
                "models stand in for (docs/design.md, 'Spread item').")
    return ("The design's W_Delta (spread over the identified configurations of the nominal arm) does "
            "not cover the Section V-A payloads of up to 3 kg; the spec's optional spread item does "
            "(`elastic-hinf spec --spread`, then `reproduce --spec`; docs/design.md, 'Spread item').")


def _paper_route_peaks(t2) -> str:
    """The paper's own design on the same sets, for the Table II difference."""
    row = t2.rows["preview_hinf"]
    unstable = row["S_max_db"]["unstable_sets"]
    peaks = (f"gives {row['S_max_db']['worst']:.1f} / {row['T_max_db']['worst']:.1f} dB" if not unstable else
             f"is unstable in {unstable} of {t2.sets} sets (its per-joint H_fb, designed on the SISO "
             "G~_0i, can leave the MIMO loop unstable: `elastic-hinf design model.json --feedback "
             "four-block` verifies it)")
    return (" The paper's own route on the same model and sets (the four-block H_fb with the "
            f"hand-tuned weights and the per-joint H_ff: Table I's four-block rows) {peaks}; its H_fb "
            "does not meet the spec the default is tuned against (docs/design.md, 'Spec, verification').")


def _output_step_sets(r) -> list[str]:
    """Fig. 12: the uncertain sets that do not settle within 1 s, by payload."""
    step = r.time_summary.get("preview_hinf", {}).get("step_settling_s")
    if not (step and step["within_1s"] < step["sets"]):
        return []
    done = [o for o in r.time_outcomes if o is not None]
    slow = sorted(o.payload for o in done if o.step_settling_s["preview_hinf"] > 1.0)
    fast = [o.payload for o in done if o.step_settling_s["preview_hinf"] <= 1.0]
    slower = (f"the slower set carries {slow[0]:.2f} kg" if len(slow) == 1 else
              f"the slower sets carry payloads of {slow[0]:.2f}-{slow[-1]:.2f} kg")
    return [f"- Fig. 12: {step['within_1s']} of {step['sets']} uncertain sets settle within 1 s after the "
            f"output step (table above); {slower}, the others at most {max(fast, default=0.0):.2f} kg. "
            + _spread_coverage(r)]


def _identification_bound() -> list[str]:
    """Identification: why the design uses the parametric W_Delta, not the FRF-based one."""
    return [
        "- Identification: the default weights were tuned on noise-free models; designed with the "
        "FRF-based W_Delta of Section III-D they lose joint 2's phase margin (Table I rows above), so "
        "the design uses the spread of the per-configuration grey-box models (docs/design.md).",
    ]


def _table_ii_inversion(r) -> list[str]:
    """Table II: an inversion-based |S|max well above the paper's, and why."""
    inv_s = r.table2.rows["inversion_based"]["S_max_db"]["worst"]
    if not inv_s > PAPER_TABLE_II["inversion_based"]["S_max_db"] + 1.0:
        return []
    return [
        f"- Table II: our inversion-based worst |S|max ({inv_s:.1f} dB) exceeds the paper's "
        f"{PAPER_TABLE_II['inversion_based']['S_max_db']} dB: "
        "its feedforward inverts the nominal model exactly, so payloads up to 3 kg, which move the "
        "first resonance well below the nominal one, leave a large I - G' G'_0^-1 near the resonances."
    ]
