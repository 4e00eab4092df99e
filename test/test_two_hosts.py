"""The simulator on one host, the controller on another: two Linux network namespaces joined
by a veth pair stand for the two computers (issue 14, item 7).

The test makes the namespaces itself (root; skipped with the reason where ``ip netns`` is
not permitted) and deletes them, and what runs in them, even when it fails. Each side's
Fast DDS uses UDP on its end of the link only (an XML profile: a transport whose interface
white list is the link's address, the built-in transports off), so every packet of the run
crosses the link: each namespace has nothing but ``lo`` and its veth end, and the
simulator's end counts the traffic. In the simulator's namespace ``sim_bridge_node`` runs
with the parameters bringup gives its own bridge and a run id; in the controller's,
``bringup --external-bridge --run-id`` starts the five controller nodes and no bridge, trusts
the one of its run id and walks JVRC-1 8 s at 0.2 m/s. The walk over the link ends where the
single-host walk ends (the in-process loop, which a single-host bringup matches to 1.8 mm).
"""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from closedloop_walking.bringup import BringupSpec, node_commands
from closedloop_walking.core.config import load_robot_config, robot_config_path
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot_config("jvrc1")
CLI = Path(sys.executable).with_name("closedloop-walking")
DURATION_S, STOP_S, VX_MPS = 8.0, 5.0, 0.2
TIMEOUT_S = 600.0
TAG = f"cw{os.getpid() % 100000}"
"""Prefix of the namespaces and interfaces this test makes (interface names: 15 chars)."""
SUBNET = f"10.213.{os.getpid() % 250}"
SIDES = {"sim": f"{SUBNET}.1", "ctl": f"{SUBNET}.2"}
"""Side → its address on the link (a /30)."""
DOMAIN = "7"  # any: no other graph can reach these namespaces


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30, check=check)


def _netns_refusal() -> str | None:
    """Why this machine cannot make network namespaces here (None: it can)."""
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    if os.geteuid() != 0:
        return "making network namespaces needs root"
    probe = f"{TAG}probe"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"`ip netns add` is not permitted here: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


def _delete(namespace: str) -> None:
    """Kill what runs in ``namespace``, then delete it (its veth end goes with it)."""
    pids = _ip("netns", "pids", namespace, check=False).stdout.split()
    for pid in pids:
        try:
            os.kill(int(pid), signal.SIGKILL)
        except ProcessLookupError:
            pass
    _ip("netns", "del", namespace, check=False)


def _profile(address: str) -> str:
    """A Fast DDS profile: UDPv4 on ``address`` only, no built-in transport."""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>link</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="link" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>link</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    """The two namespaces and the veth pair: side → (namespace, environment for its
    processes); deleted afterwards whatever happened."""
    refusal = _netns_refusal()
    if refusal is not None:
        pytest.skip(refusal)
    directory = tmp_path_factory.mktemp("link")
    names = {side: f"{TAG}{side}" for side in SIDES}
    ends = {"sim": f"{TAG}a", "ctl": f"{TAG}b"}
    try:
        for namespace in names.values():
            _ip("netns", "add", namespace)
        _ip("link", "add", ends["sim"], "type", "veth", "peer", "name", ends["ctl"])
        environments = {}
        for side, namespace in names.items():
            _ip("link", "set", ends[side], "netns", namespace)
            _ip("-n", namespace, "addr", "add", f"{SIDES[side]}/30", "dev", ends[side])
            _ip("-n", namespace, "link", "set", ends[side], "up")
            _ip("-n", namespace, "link", "set", "lo", "up")
            profile = directory / f"{side}.xml"
            profile.write_text(_profile(SIDES[side]))
            env = {k: v for k, v in os.environ.items() if k != "FASTDDS_BUILTIN_TRANSPORTS"}
            env |= {"ROS_DOMAIN_ID": DOMAIN, "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile),
                    "RCUTILS_COLORIZED_OUTPUT": "0",
                    "ROS_LOG_DIR": str(directory / f"ros_log_{side}")}  # fmt: skip
            environments[side] = (namespace, env)
        yield environments, ends
    finally:
        for namespace in names.values():
            _delete(namespace)
        _ip("link", "del", ends["sim"], check=False)  # if it never moved into a namespace


def _in(namespace: str, command: list[str]) -> list[str]:
    return ["ip", "netns", "exec", namespace, *command]


@pytest.fixture(scope="module")
def walk_over_the_link(link, tmp_path_factory):
    """The bridge in one namespace, bringup in the other: (bringup's exit code and output,
    summary, the sim side's link statistics after the walk)."""
    environments, ends = link
    (sim_ns, sim_env), (ctl_ns, ctl_env) = environments["sim"], environments["ctl"]
    run_id = f"link{os.getpid()}"
    spec = BringupSpec(ROBOT, robot_config_path("jvrc1"), DURATION_S, VX_MPS, stop_s=STOP_S)
    bridge_command = node_commands(spec, run_id)["sim_bridge_node"]
    bridge = subprocess.Popen(
        _in(sim_ns, bridge_command), env=sim_env, stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    out = tmp_path_factory.mktemp("walk")
    base = [str(CLI)] if CLI.exists() else [sys.executable, "-m", "closedloop_walking.cli"]
    try:
        done = subprocess.run(
            _in(ctl_ns, [*base, "bringup", "--robot", "jvrc1", "--external-bridge",
                         "--run-id", run_id, "--duration", str(DURATION_S), "--stop",
                         str(STOP_S), "--vx", str(VX_MPS), "--out", str(out)]),
            cwd=REPO_ROOT, env=ctl_env, capture_output=True, text=True, timeout=TIMEOUT_S,
        )  # fmt: skip
        statistics = _ip("-n", sim_ns, "-s", "-j", "link", "show", ends["sim"]).stdout
        links = {side: _ip("-n", ns, "-o", "link").stdout for side, (ns, _) in environments.items()}
    finally:
        bridge.send_signal(signal.SIGINT)  # bringup does not stop a bridge it did not start
        try:
            bridge.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            bridge.kill()
            bridge.wait()
    summary = json.loads((out / "summary.json").read_text())
    return done, summary, json.loads(statistics)[0]["stats64"], links


def test_the_walk_over_the_link_ends_where_the_single_host_walk_ends(walk_over_the_link):
    done, summary, _, _ = walk_over_the_link
    assert done.returncode == 0, done.stderr[-4000:]
    assert "waiting for an external sim_bridge_node of run" in done.stderr
    assert "sim_bridge_node" not in summary["exit_codes"]  # not bringup's to start or stop
    assert summary["first_tick_s"] == 0.0 and not summary["fell"]
    bridge = summary["diagnostics"]["sim_bridge_node: MuJoCo simulation"]
    assert bridge["timeouts"] == "0" and bridge["run_id"] == summary["run_id"]
    spec = SimulationSpec(robot=ROBOT, vx_mps=VX_MPS, duration_s=DURATION_S, stop_s=STOP_S)
    in_process = np.array(run_simulation(spec).summary["final_base_xy"])
    difference = np.linalg.norm(np.array(summary["final_base_xy"]) - in_process)
    print(f"over the link: final base xy {summary['final_base_xy']}, in process "
          f"{in_process.tolist()}: {1e3 * difference:.2f} mm; real-time factor "
          f"{summary['real_time_factor']:.2f}")  # fmt: skip
    assert difference < 0.005


def test_every_packet_crossed_the_link(walk_over_the_link):
    _, summary, statistics, links = walk_over_the_link
    for side, listing in links.items():  # nothing to leave by but the link
        names = sorted(line.split(":")[1].strip().split("@")[0] for line in listing.splitlines())
        assert names == sorted(["lo", f"{TAG}{'a' if side == 'sim' else 'b'}"]), listing
    ticks = round(DURATION_S / ROBOT.force_control.wbc_period_s)
    print(f"sim end of the link: {statistics['tx']['packets']} packets out, "
          f"{statistics['rx']['packets']} in, for {ticks} ticks")  # fmt: skip
    # each tick: the bridge's six sensor messages out, the joint command in
    assert statistics["tx"]["packets"] >= 6 * ticks and statistics["rx"]["packets"] >= ticks
