"""Real time over DDS (issue 14, item 2): the split graph with nobody waiting, as on a robot.

``closedloop-walking bringup --realtime``: the bridge runs free on the wall clock (it
publishes the sensors every δ and applies the newest command), ``wbc_node`` answers the
newest sensors, the pipeline the newest pendulum state, the IS-MPC's answer applied with its
real latency. JVRC-1 walks 20 s at 0.2 m/s (command until 17 s) and takes a 10 N s lateral
push (100 N for 0.1 s at 8 s, on the base): the walking criteria of test/test_humanoid.py
(not fallen, base tilt < 10°, within 0.3 m of the commanded end point, no controller error),
and the counters a robot's operator reads (every whole-body tick answered; late or missing
IS-MPC answers held and counted, reported in the summary).

The bridge runs at :data:`REAL_TIME_FACTOR` of the wall clock, not the issue's 1×: on the
loaded 2-core machine this was written on (load average 6-10), the in-process controller
alone ran at 0.19× real time, so no graph could hold 1× there (docs/realtime.md has the 1×
figures); at 0.1× the answers of the IS-MPC applied 10 ms (2 ticks) of sim time after the
state was measured, the latency :data:`LATENCY_S` the state sent is predicted over.
Isolation as in the other node tests: this run's ROS domain, UDP-only Fast DDS.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from dds_isolation import dds_settings

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).with_name("closedloop-walking")
DURATION_S, STOP_S, VX_MPS = 20.0, 17.0, 0.2
PUSH = "8.0:0,100,0:0.1"  # 10 N s lateral (+y, world) on the base, mid-walk
REAL_TIME_FACTOR = 0.1
"""Sim seconds per wall second of the free-running bridge in this test (module docstring)."""
LATENCY_S = 0.01
"""The IS-MPC answer latency the prediction assumes [s] (module docstring)."""
TIMEOUT_S = 60.0 + DURATION_S / REAL_TIME_FACTOR + 120.0  # start-up, the walk, the ends


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """One real-time bringup of the scenario: its summary."""
    out = tmp_path_factory.mktemp("realtime")
    env = {**os.environ, **dds_settings(145, tmp_path_factory.mktemp("ros_log"))}
    base = [str(CLI)] if CLI.exists() else [sys.executable, "-m", "closedloop_walking.cli"]
    done = subprocess.run(
        [*base, "bringup", "--robot", "jvrc1", "--realtime",
         "--real-time-factor", str(REAL_TIME_FACTOR), "--latency-compensation", "predict",
         "--latency", str(LATENCY_S), "--duration", str(DURATION_S),
         "--stop", str(STOP_S), "--vx", str(VX_MPS), "--push", PUSH, "--out", str(out)],
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=TIMEOUT_S,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    summary = json.loads((out / "summary.json").read_text())
    print(json.dumps({key: summary.get(key) for key in ("realtime", "fell", "final_error_m",
                                                        "max_base_tilt_deg")}))  # fmt: skip
    return summary


def test_jvrc1_walks_20_s_in_real_time_and_takes_a_10_n_s_lateral_push(walk):
    assert walk["schedule"] == "free_running"
    assert walk["pushes"] and walk["pushes"][0]["impulse_n_s"] == pytest.approx(10.0)
    assert not walk["fell"], walk
    assert walk["duration_s"] == pytest.approx(DURATION_S, abs=0.01)
    assert walk["max_base_tilt_deg"] < 10.0
    assert walk["final_error_m"] < 0.3
    assert walk["distance_m"] > 0.8 * VX_MPS * STOP_S
    wbc = walk["diagnostics"]["wbc_node: state estimation and whole-body control"]
    assert wbc["controller_errors"] == "0" and wbc["bad_ticks"] == "0"


def test_late_and_missing_answers_are_counted_and_reported(walk):
    """The robot never waits: what came late is held and counted, in /diagnostics and in
    the summary; the bridge says how many ticks were answered before it stepped past them."""
    wbc = walk["diagnostics"]["wbc_node: state estimation and whole-body control"]
    bridge = walk["diagnostics"]["sim_bridge_node: MuJoCo simulation"]
    for key in ("updates", "late_answers", "missing_answers", "held_updates"):
        assert wbc[key].isdigit(), key
    updates = int(wbc["updates"])
    assert updates >= 0.9 * DURATION_S / 0.05  # IS-MPC answers applied (Δt = 0.05 s)
    on_time, late = int(bridge["ticks_on_time"]), int(bridge["ticks_late"])
    assert on_time + late >= 0.99 * DURATION_S / 0.005
    assert float(bridge["tick_on_time_ratio"]) == pytest.approx(on_time / (on_time + late),
                                                                abs=1e-4)  # fmt: skip
