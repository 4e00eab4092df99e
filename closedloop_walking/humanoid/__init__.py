"""The humanoid closed loop: MuJoCo robots driven by the walking controller."""
