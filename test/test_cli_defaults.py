"""The humanoid walk's velocity default: forward only when no other motion is asked for."""

import pytest

from closedloop_walking.cli import DEFAULT_VX_MPS, _default_forward_velocity, build_parser


@pytest.mark.parametrize(
    "argv, vx",
    [
        (["simulate", "--out", "x"], DEFAULT_VX_MPS),
        (["simulate", "--out", "x", "--vy", "0.1"], 0.0),
        (["simulate", "--out", "x", "--wz", "0.2"], 0.0),
        (["simulate", "--out", "x", "--step-in-place"], 0.0),
        (["simulate", "--out", "x", "--vx", "0.1", "--wz", "0.2"], 0.1),
        (["bringup", "--vy", "-0.1"], 0.0),
        (["bringup"], DEFAULT_VX_MPS),
    ],
)
def test_an_unset_forward_velocity_follows_the_other_motions(argv, vx):
    args = build_parser().parse_args(argv)
    _default_forward_velocity(args)
    assert args.vx == vx


def test_a_pendulum_walk_keeps_its_own_default():
    args = build_parser().parse_args(["lipm", "--out", "x"])
    _default_forward_velocity(args)
    assert args.vx == 0.2
