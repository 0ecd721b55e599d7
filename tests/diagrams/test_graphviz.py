"""The diagram pictures' Graphviz sources are the same file for the same diagram in every run."""

import subprocess
import sys

from diagrams.graphviz import canonical_dot
from tests.support.sampled_arms import _cli_env

BUILD = """
from diagrams.experiments import build_tracking_loop
from diagrams.graphviz import canonical_dot
from diagrams.pid_tuning import tune_pid
from systems.arm_parameters import assist_arm
arm = assist_arm()
print(canonical_dot(build_tracking_loop(tune_pid(arm), arm).diagram.GetGraphvizString(max_depth=1)))
"""


def test_edge_runs_are_sorted_and_other_lines_kept_in_place():
    text = "digraph {\nb -> c\na -> b\nsubgraph x {\nz -> y\n}\n}\n"
    assert canonical_dot(text) == "digraph {\na -> b\nb -> c\nsubgraph x {\nz -> y\n}\n}\n"


def test_two_processes_write_the_same_source():
    # Drake's own GetGraphvizString lists some edges in a different order in each process
    # (measured: 3 of its 17 edges moved between two runs of this loop)
    outs = [subprocess.run([sys.executable, "-c", BUILD], env=_cli_env(), capture_output=True, text=True,
                           check=True).stdout for _ in range(2)]
    assert outs[0] == outs[1] and outs[0].count(" -> ") == 17


def test_system_ids_are_numbered_in_order_so_a_later_build_writes_the_same_source():
    # Drake names nodes and clusters by the system's id, a count of the systems built so far in the
    # process: reproduce builds some loops in worker processes, which shifts every id
    from diagrams.experiments import build_tracking_loop
    from diagrams.pid_tuning import tune_pid
    from systems.arm_parameters import assist_arm

    arm = assist_arm()
    pid = tune_pid(arm)
    first, second = (build_tracking_loop(pid, arm).diagram.GetGraphvizString(max_depth=1) for _ in range(2))
    assert first != second  # other ids
    assert canonical_dot(first) == canonical_dot(second)
    text = canonical_dot(first)
    assert text.startswith("digraph _") and " -> " in text and "PORT=" in text
    assert canonical_dot("digraph _41 {\nsubgraph cluster41diagram {\ns7 -> s41out:0:w\n}\n}\n") == \
        "digraph _1 {\nsubgraph cluster1diagram {\ns0 -> s1out:0:w\n}\n}\n"


def test_a_path_that_looks_like_an_option_is_a_file(tmp_path, monkeypatch):
    # "--out=-Tfoo" once reached Graphviz as the option -Tfoo
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

    from diagrams.graphviz import graphviz_executable, write_diagram_graphviz

    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource([1.0]))
    sink = b.AddSystem(VectorLogSink(1))
    b.Connect(src.get_output_port(), sink.get_input_port())
    monkeypatch.chdir(tmp_path)
    files = write_diagram_graphviz(b.Build(), "-Tfoo")
    assert files["dot"] == tmp_path / "-Tfoo.dot" and files["dot"].read_text().count(" -> ") == 1
    if graphviz_executable() is not None:
        assert files["png"] == tmp_path / "-Tfoo.png" and files["png"].stat().st_size > 0
