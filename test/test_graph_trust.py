"""The rules by which bringup trusts its graph and judges its run (no DDS here).

Known answers: the publishers of a clean run pass; a stray bridge (a second
``sim_bridge_node`` on the clock), a node that is not the topic's owner, a bridge of another
run id are named; a respawned node's lingering process is allowed; each outcome of a run has
its exit code and one line, the cause first.
"""

from closedloop_walking.graph_trust import (
    EXIT_CODES,
    bridge_timeouts,
    foreign_run,
    owners,
    stranger,
    verdict,
)

BRIDGE = ("/clock", "/joint_states")
STAGES = {"/mpc/prediction": "mpc_node"}
ALLOWED = owners(BRIDGE, STAGES, "wbc_node")
STARTED = {"sim_bridge_node": 1, "mpc_node": 1, "wbc_node": 1, "bringup": 1}


def test_the_publishers_of_a_clean_run_pass():
    clean = {"/clock": ["sim_bridge_node"], "/joint_states": ["sim_bridge_node"],
             "/mpc/prediction": ["mpc_node"], "joint_commands": ["wbc_node", "bringup"],
             "/diagnostics": ["anyone", "else"]}  # fmt: skip
    assert stranger(clean, ALLOWED, STARTED) is None
    assert stranger({"/clock": []}, ALLOWED, {}) is None  # nothing started, nothing there


def test_a_stray_bridge_is_named_before_and_after_this_runs_bridge_starts():
    before = stranger({"/clock": ["sim_bridge_node"]}, ALLOWED, {"bringup": 1})
    assert before.startswith("/clock has 1 publisher(s) named sim_bridge_node where this run")
    assert "started 0: a stray graph" in before
    after = stranger({"/clock": ["sim_bridge_node"] * 2}, ALLOWED, STARTED)
    assert "/clock has 2 publisher(s)" in after and "started 1" in after


def test_a_publisher_that_does_not_own_the_topic_is_named():
    problem = stranger({"/mpc/prediction": ["teleop"]}, ALLOWED, STARTED)
    assert problem == "/mpc/prediction is published by teleop, not by this run's mpc_node"
    other_namespace = stranger({"/clock": ["/robot2/sim_bridge_node"]}, ALLOWED, STARTED)
    assert "published by /robot2/sim_bridge_node" in other_namespace


def test_a_respawned_node_may_linger_until_its_lease_ends():
    lingering = {"/mpc/prediction": ["mpc_node", "mpc_node"]}
    assert stranger(lingering, ALLOWED, STARTED) is not None
    assert stranger(lingering, ALLOWED, {**STARTED, "mpc_node": 2}) is None


def test_a_bridge_of_another_run_is_named():
    assert foreign_run({"abc"}, "abc") is None
    assert foreign_run(set(), "abc") is None
    assert foreign_run({"abc", ""}, "abc") == (
        "a sim_bridge_node of another run (run id none, this run's is 'abc') is here"
    )


def test_each_outcome_has_its_exit_code_and_one_line_cause_first():
    bridge = {"sim_bridge_node: MuJoCo simulation": {"timeouts": "3"}}
    died = [{"node": "mpc_node", "exit_code": -9, "sim_time_s": 1.5}]
    assert verdict({"fell": False}) == (0, None)
    assert verdict({"refused": "x", "died": died}) == (EXIT_CODES["refused"], "refused: x")
    assert verdict({"start_failure": "y"}) == (1, "start failed: y")
    code, line = verdict({"died": died, "fell": True, "fell_at_s": 2.0})  # the cause: the node
    assert code == 1 and line == "mpc_node died (exit code -9) at t = 1.500 s and was not respawned"
    code, line = verdict({"diagnostics": bridge, "fell": True, "fell_at_s": 2.0})
    assert code == 4 and line.startswith("the bridge advanced 3 tick(s) on its lockstep timeout")
    fell = {"fell": True, "fell_at_s": 3.155, "fall_reason": "base tilted 30.1 deg, above 30"}
    assert verdict(fell) == (3, "the robot fell at t = 3.155 s (base tilted 30.1 deg, above 30)")
    assert verdict({"interrupted": True}) == (130, "interrupted")
    assert len(set(EXIT_CODES.values())) == len(EXIT_CODES) and 2 not in EXIT_CODES.values()


def test_the_bridge_timeouts_come_from_its_last_diagnostics():
    assert bridge_timeouts({}) == 0
    assert bridge_timeouts({"wbc_node: x": {"timeouts": "9"}}) == 0
    assert bridge_timeouts({"sim_bridge_node: MuJoCo simulation": {"timeouts": "2"}}) == 2
