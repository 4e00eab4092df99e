"""Whether a bringup's graph is its own, and how its run ended: the rules, without DDS.

``closedloop-walking bringup`` (:mod:`closedloop_walking.bringup`) starts a bridge and the
controller nodes in one ROS domain and namespace, and must not walk on anyone else's: a
stray free-running ``sim_bridge_node`` in the same domain once gave it its ``/clock`` and
sensors, and the run reported ``fell: false``. The checks here take what the graph shows
(the publishers of each topic, by node name; the run id on the bridge's ``/diagnostics``)
and say, in one line, what is wrong:

- :func:`stranger`: a topic of the run published by a node that is not the one of this run
  that owns it, or by more of them than this run started (a stray graph: same names too);
- :func:`foreign_run`: a bridge whose ``/diagnostics`` carry another run id.

:func:`verdict` turns a finished run's summary into the exit code and the one line that
says why it failed (:data:`EXIT_CODES`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

EXIT_CODES = {
    "ok": 0,
    "node": 1,  # a node failed to start, died without respawn, or sim time stalled
    "fell": 3,  # the robot fell
    "timeouts": 4,  # the bridge advanced on its lockstep timeout
    "refused": 5,  # the graph is not this run's own
    "interrupted": 130,
}
"""Exit code of bringup by outcome (2 is the command line's own: bad arguments)."""


def owners(bridge_topics: Iterable[str], stage_topics: Mapping[str, str], whole_body: str):
    """Topic → the node names that may publish it in this run: the bridge's sensors and
    clock, each stage's outputs, and the joint commands (the whole-body node's answers and
    bringup's release)."""
    allowed = {topic: ("sim_bridge_node",) for topic in bridge_topics}
    allowed |= {topic: (node,) for topic, node in stage_topics.items()}
    allowed["joint_commands"] = (whole_body, "bringup")
    return allowed


def stranger(
    publishers: Mapping[str, list[str]],
    allowed: Mapping[str, tuple[str, ...]],
    started: Mapping[str, int],
) -> str | None:
    """The first topic of ``publishers`` (topic → the names of the nodes publishing it, in
    this run's namespace) published by a node that is not allowed to, or by more nodes of
    an allowed name than this run started (``started``: name → processes started, the
    respawned included: a killed process stays in the graph until its lease ends); None if
    every publisher is accounted for."""
    for topic, names in publishers.items():
        permitted = allowed.get(topic)
        if permitted is None:
            continue
        for name in sorted(set(names)):
            count = names.count(name)
            if name not in permitted:
                return f"{topic} is published by {name}, not by this run's {permitted[0]}"
            if count > started.get(name, 0):
                return (
                    f"{topic} has {count} publisher(s) named {name} where this run started "
                    f"{started.get(name, 0)}: a stray graph shares this ROS domain and namespace"
                )
    return None


def foreign_run(run_ids: Iterable[str], own: str) -> str | None:
    """Why a bridge's ``/diagnostics`` run id (every one seen) is not this run's, or None."""
    others = sorted(set(run_ids) - {own})
    if not others:
        return None
    shown = ", ".join(repr(r) if r else "none" for r in others)
    return f"a sim_bridge_node of another run (run id {shown}, this run's is {own!r}) is here"


def verdict(summary: Mapping) -> tuple[int, str | None]:
    """``(exit code, the one line saying why)`` of a finished run (None: it succeeded).

    In order: refused (not its own graph), a start failure or stall, a node dead for good,
    the bridge's timeouts, a fall, an interruption. A fall after a node died names the
    node: the death is the cause."""
    if summary.get("refused"):
        return EXIT_CODES["refused"], f"refused: {summary['refused']}"
    if summary.get("start_failure"):
        return EXIT_CODES["node"], f"start failed: {summary['start_failure']}"
    for death in summary.get("died", ()):
        t = death.get("sim_time_s")
        when = "" if t is None else f" at t = {t:.3f} s"
        return EXIT_CODES["node"], (
            f"{death['node']} died (exit code {death['exit_code']}){when} and was not respawned"
        )
    timeouts = bridge_timeouts(summary.get("diagnostics", {}))
    if timeouts:
        return EXIT_CODES["timeouts"], (
            f"the bridge advanced {timeouts} tick(s) on its lockstep timeout (a node did not "
            "answer): this is not the deterministic walk"
        )
    if summary.get("fell"):
        return EXIT_CODES["fell"], f"the robot fell at t = {summary['fell_at_s']:.3f} s " + (
            f"({summary.get('fall_reason', 'fall rule')})"
        )
    if summary.get("interrupted"):
        return EXIT_CODES["interrupted"], "interrupted"
    return EXIT_CODES["ok"], None


def bridge_timeouts(diagnostics: Mapping[str, Mapping[str, str]]) -> int:
    """The ``timeouts`` count of the bridge's last ``/diagnostics`` (0 if none came)."""
    for name, values in diagnostics.items():
        if name.startswith("sim_bridge_node"):
            return int(values.get("timeouts", "0") or 0)
    return 0
