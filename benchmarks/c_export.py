"""Benchmark: one call of the exported C step function, compiled -O2, in ns.

The default design's law (four-block H_fb, coupled n x n preview H_ff, Na = 7, built-in arm's
Drake linearizations) is exported by :mod:`diagrams.c_export`, compiled with a small driver that
times 10^6 calls of ``bench_step``, of ``bench_remainder`` (the coupled loop's nonlinear
remainder feedforward) and of ``bench_compensate`` with ``clock_gettime`` (inputs vary per call so
nothing is hoisted), and prints the cost of one whole sample (the three). Budget per sample:
Ts = 4 ms; target for the whole sample <= 5 us on one core.

Run::

    .venv/bin/python benchmarks/c_export.py
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from design.control.coupled_preview import design_coupled_feedforward  # noqa: E402
from design.control.pipeline import design_controllers  # noqa: E402
from diagrams.c_export import export_c  # noqa: E402
from diagrams.design_inputs import model_design_inputs  # noqa: E402
from systems.arm_parameters import assist_arm  # noqa: E402

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "bench.h"
static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
int main(void) {
    bench_state s;
    double ta[BENCH_N] = {0.0}, th[BENCH_N] = {0.0}, dth[BENCH_N] = {0.0}, u[BENCH_N], tau[BENCH_N];
    double acc = 0.0, t0, t1; long k, calls = 1000000; int i;
    bench_reset(&s, ta);
    t0 = now();
    for (k = 0; k < calls; ++k) {
        for (i = 0; i < BENCH_N; ++i) { ta[i] = 1e-3 * (double)(k % 97); th[i] = 0.9e-3 * (double)(k % 89); }
        bench_step(&s, ta, th, u);
        acc += u[0];
        if (k % 4096 == 0) bench_reset(&s, ta);
    }
    t1 = now();
    printf("step %.1f ns\n", 1e9 * (t1 - t0) / calls);
    t0 = now();
    for (k = 0; k < calls; ++k) {
        th[0] = 1e-3 * (double)(k % 97); dth[1] = 1e-2 * (double)(k % 13); u[0] = 0.1;
        bench_compensate(th, dth, u, tau);
        acc += tau[1];
    }
    t1 = now();
    printf("compensate %.1f ns\n", 1e9 * (t1 - t0) / calls);
    {
        bench_remainder_state rs;
        double jet[5 * BENCH_N] = {0.0}, ures[BENCH_N];
        bench_remainder_rest(&rs, jet, ures);
        t0 = now();
        for (k = 0; k < calls; ++k) {
            jet[0] = 1e-3 * (double)(k % 97); jet[3] = 1e-2 * (double)(k % 13);
            jet[8] = 0.1 * (double)(k % 7);
            bench_remainder(&rs, jet, ures);
            acc += ures[0];
            if (k % 4096 == 0) bench_remainder_rest(&rs, jet, ures);
        }
        t1 = now();
        printf("remainder %.1f ns\n", 1e9 * (t1 - t0) / calls);
    }
    return acc == 12345.678 ? 1 : 0;
}
"""


def main() -> int:
    cc = shutil.which("cc")
    if cc is None:
        print("no C compiler 'cc': nothing to time")
        return 1
    di = model_design_inputs()
    d = design_controllers(di.G0, di.w_delta, di.resonance_range_hz)
    d = replace(d, coupled=design_coupled_feedforward(di.G0, d.joints, d.sample_time, d.anticipation_samples))
    with tempfile.TemporaryDirectory() as tmp:
        _, c = export_c(d.law, assist_arm(), tmp, "bench", remainder=True)
        (Path(tmp) / "main.c").write_text(DRIVER)
        exe = Path(tmp) / "bench"
        subprocess.run([cc, "-std=c99", "-O2", "-I", tmp, str(c), str(Path(tmp) / "main.c"), "-o", str(exe),
                        "-lm"], check=True)
        out = subprocess.run([str(exe)], capture_output=True, text=True).stdout
    states = d.law.feedback_system().nstates + d.law.feedforward_order()
    total = 0.0
    for line in out.splitlines():
        what, ns, _ = line.split()
        total += float(ns)
        print(f"C {what} (-O2, {states} controller states, coupled H_ff, Na = {d.anticipation_samples}): "
              f"{float(ns):.0f} ns per call (budget Ts = {d.sample_time * 1e3:g} ms)")
    print(f"one whole sample (step, remainder, compensate): {total:.0f} ns (target <= 5000 ns)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
