"""Test tiers: ``slow`` marks tests that run long simulations (MuJoCo walks, pendulum
episodes) or start ROS processes. ``make test`` runs everything; ``make test-fast`` runs
``-m "not slow"``."""


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: long simulations or ROS processes (deselected by make test-fast)"
    )
