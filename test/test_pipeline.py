"""The lockstep pipeline (closedloop_walking/nodes/pipeline.py) and its stage nodes.

Plain parts: the join by stamp (complete sets only, in stamp order, the ``previous`` input,
answers cached and repeated, nothing answered twice). The stage nodes as processes: a bad
or mistyped parameter file ends each with exit code 1 and one line naming the file and the
key; each runs its own parameters read-only. The pipeline end to end is in
test_acceptance_dds.py and test_bringup.py.
"""

import math
import os
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import rclpy
from dds_isolation import dds_settings

from closedloop_walking.core.config import robot_config_path
from closedloop_walking.core.footsteps import Foot, FootstepPlan, SoleContact, SolePose, Stance
from closedloop_walking.core.ismpc import MpcState
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.pipeline import ANSWER_CACHE, Input, StampJoin, repeat, run_pending
from closedloop_walking.nodes.wbc_node import (
    FIRST_RESEND_S,
    RESEND_MARGIN_S,
    RESTART_RESEND_S,
    resend_due,
)

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = robot_config_path("jvrc1")
STAGES = {
    "feasibility_node": "closedloop_walking.nodes.feasibility_node",
    "force_distribution_node": "closedloop_walking.nodes.force_distribution_node",
    "wbc_node": "closedloop_walking.nodes.wbc_node",
}


class Recorder:
    """What ``run_pending`` publishes, and the answers it asked for."""

    def __init__(self):
        self.published: list[tuple[str, object]] = []
        self.asked: list[tuple[int, dict]] = []

    def answer(self, stamp, inputs):
        self.asked.append((stamp, dict(inputs)))
        return [("out", f"answer {stamp}")]

    def publish(self, publisher, message):
        self.published.append((publisher, message))


def test_a_stamp_is_answered_once_all_its_inputs_are_in_and_in_stamp_order():
    join = StampJoin([Input("state"), Input("plan")])
    r = Recorder()
    join.add("state", 10, "s10")
    join.add("state", 20, "s20")
    join.add("plan", 20, "p20")  # 20 complete, but 10 is not: nothing is answered out of order
    run_pending(join, r.answer, r.publish)
    assert r.asked == []
    join.add("plan", 10, "p10")
    run_pending(join, r.answer, r.publish)
    assert [stamp for stamp, _ in r.asked] == [10, 20]
    assert r.asked[0][1] == {"state": "s10", "plan": "p10"}
    assert r.published == [("out", "answer 10"), ("out", "answer 20")]
    run_pending(join, r.answer, r.publish)  # nothing new: nothing answered twice
    assert len(r.asked) == 2


def test_the_previous_input_is_the_one_of_the_stamp_answered_before():
    join = StampJoin([Input("state"), Input("executed", previous=True)])
    r = Recorder()
    join.add("state", 10, "s10")
    run_pending(join, r.answer, r.publish)  # the first answer: nothing executed before
    assert r.asked == [(10, {"state": "s10", "executed": None})]
    join.add("state", 20, "s20")
    join.add("executed", 20, "e20")  # the wrong stamp: 20 needs the plan executed at 10
    run_pending(join, r.answer, r.publish)
    assert len(r.asked) == 1
    join.add("executed", 10, "e10")
    run_pending(join, r.answer, r.publish)
    assert r.asked[1] == (20, {"state": "s20", "executed": "e10"})


def test_an_answered_stamp_is_repeated_from_the_cache_and_old_ones_are_forgotten():
    join = StampJoin([Input("state")])
    r = Recorder()
    for stamp in range(1, ANSWER_CACHE + 3):
        join.add("state", stamp, f"s{stamp}")
    run_pending(join, r.answer, r.publish)
    assert len(r.asked) == ANSWER_CACHE + 2
    r.published.clear()
    assert repeat(join, ANSWER_CACHE + 2, r.publish)  # a re-sent state: the same messages
    assert r.published == [("out", f"answer {ANSWER_CACHE + 2}")]
    assert not repeat(join, 1, r.publish)  # beyond the cache
    assert not repeat(join, 99, r.publish)  # never answered
    join.add("state", 1, "late")  # an old stamp arriving late is not answered again
    run_pending(join, r.answer, r.publish)
    assert len(r.asked) == ANSWER_CACHE + 2


def test_a_state_is_sent_again_when_lost_after_a_restart_or_to_discovery():
    """The whole-body node's re-send rule [s of wall time]: the state sent at 0, a reader of
    it that appeared at 0.2 s. Before the first answer that reader is discovery, not a
    restart (the full suite saw one at t = 0 sent again as a restart): only the first-state
    rule applies, once the graph is whole. After it, a restarted stage is served after the
    margin; with no new reader, only a lost message's timeout sends it again."""
    resend_s, reader_s = 10.0, 0.2
    restart_s = max(reader_s + RESEND_MARGIN_S, RESTART_RESEND_S)
    assert restart_s < FIRST_RESEND_S
    for first in (True, False):
        for connected in (True, False):
            due = [resend_due(t, 0.0, reader_s, first, connected, resend_s)
                   for t in (restart_s, FIRST_RESEND_S)]  # fmt: skip
            assert due == ([False, connected] if first else [connected, connected])
    lost = [resend_due(t, 0.0, None, False, True, resend_s) for t in (FIRST_RESEND_S, resend_s)]
    assert lost == [False, True]
    assert not resend_due(FIRST_RESEND_S - 1e-3, 0.0, None, True, True, resend_s)


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    return {**os.environ, **dds_settings(0, tmp_path_factory.mktemp("ros_log"))}


def node_command(name: str, params_file: Path, *extra: str) -> list[str]:
    script = Path(sys.executable).with_name(name)
    base = [str(script)] if script.exists() else [sys.executable, "-m", STAGES[name]]
    return [*base, "--ros-args", "--params-file", str(params_file), *extra]


def run(command: list[str], env) -> tuple[int, list[str]]:
    process = subprocess.Popen(
        command, cwd=REPO_ROOT, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        stdout, stderr = process.communicate(timeout=30.0)
    finally:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()
    return process.returncode, [line for line in (stdout + stderr).splitlines() if line.strip()]


@pytest.mark.parametrize("name", STAGES)
def test_a_mistyped_parameter_file_ends_a_stage_with_one_line_naming_the_key(
    name, dds_env, tmp_path
):
    text = ROBOT_FILE.read_text(encoding="utf-8")
    bad = tmp_path / "jvrc1_bad.yaml"
    bad.write_text(text.replace("mass_kg: 62.4", "mass_kg: heavy"), encoding="utf-8")
    code, lines = run(node_command(name, bad), dds_env)
    assert code == 1
    assert len(lines) == 1, lines
    assert "body.mass_kg" in lines[0] and bad.name in lines[0]


@pytest.mark.parametrize(
    ("name", "parameter", "key"),
    [
        ("feasibility_node", "adapt:=maybe", "adapt"),
        ("force_distribution_node", "diagnostics_period_s:=-1.0", "diagnostics_period_s"),
        ("wbc_node", "scheme:=open-loop", "scheme"),
        ("mpc_node", "scheme:=open-loop", "scheme"),
        ("feasibility_node", "scheme:=stabilizer", "scheme"),
        ("force_distribution_node", "scheme:=closed", "scheme"),
        ("wbc_node", "pendulum_resend_s:=0.0", "pendulum_resend_s"),
    ],
)
def test_a_bad_node_parameter_ends_a_stage_with_one_line_naming_it(name, parameter, key, dds_env):
    code, lines = run(node_command(name, ROBOT_FILE, "-p", parameter), dds_env)
    assert code == 1
    assert len(lines) == 1, lines
    assert key in lines[0]


@pytest.fixture
def feasibility_here(dds_env):
    """feasibility_node in this process (its own context); its answers are called directly."""
    from rclpy.context import Context

    from closedloop_walking.nodes.feasibility_node import FeasibilityNode

    context = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(ROBOT_FILE)], context=context)
    node = FeasibilityNode(context=context, start_parameter_services=False)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_a_malformed_first_reference_is_answered_standing_on_the_measured_soles(
    feasibility_here,
):
    """Before any plan was executed, a /footsteps the stage cannot decode used to get no
    answer (the MPC, force distribution and whole-body nodes then waited for it); now the
    stage answers standing on the two soles /pendulum/state measures on the ground, and
    without them it still cannot answer (counted as a failure)."""
    left, right = SolePose(0.02, 0.1, 0.05), SolePose(-0.01, -0.09, -0.02)
    contacts = (SoleContact(Foot.LEFT, -math.inf, left), SoleContact(Foot.RIGHT, 1.2, right))
    state = MpcState(1.5, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), contacts)
    inputs = {
        m.PENDULUM_STATE_TOPIC: state, m.FOOTSTEPS_TOPIC: None, m.OPTIMIZED_FOOTSTEPS_TOPIC: None,
        m.PREDICTION_TOPIC: None,
    }  # fmt: skip
    [(publisher, message)] = feasibility_here.answer(1_500_000_000, inputs)
    assert publisher is feasibility_here.feasible_pub
    assert m.plan_from_msg(message) == FootstepPlan.standing(Stance(left=left, right=right))
    one_sole = {**inputs, m.PENDULUM_STATE_TOPIC: replace(state, contacts=contacts[:1])}
    assert feasibility_here.answer(1_550_000_000, one_sole) == []
    assert feasibility_here.counters["failures"] == 1
