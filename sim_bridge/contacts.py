"""Ground truth from MuJoCo's contacts: the wrench on a sole, and the CoP of a wrench.

:func:`sole_contact_wrench` sums ``mj_contactForce`` over the active contacts of one sole geom
and expresses the result at the sole frame: it is what an ideal ankle F/T sensor would
measure, computed independently of MuJoCo's ``force``/``torque`` sensors (the standing test
compares the two).
"""

from __future__ import annotations

import mujoco
import numpy as np

MIN_NORMAL_FORCE_N = 1e-6
"""Below this vertical force the CoP is undefined (returned as NaN)."""


def sole_contact_wrench(
    model: mujoco.MjModel, data: mujoco.MjData, sole_geom_id: int, sole_site_id: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """(force [N], torque [N·m] about the sole origin, number of contacts) of the ground on
    the sole geom, in the sole (site) frame."""
    rotation = data.site_xmat[sole_site_id].reshape(3, 3)  # sole -> world
    origin = data.site_xpos[sole_site_id]
    force_world, torque_world = np.zeros(3), np.zeros(3)
    local = np.zeros(6)
    count = 0
    for i in range(data.ncon):
        contact = data.contact[i]
        if contact.exclude or sole_geom_id not in (contact.geom1, contact.geom2):
            continue
        mujoco.mj_contactForce(model, data, i, local)
        frame = contact.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), tangents
        on_geom2 = frame.T @ local[:3]
        force = on_geom2 if contact.geom2 == sole_geom_id else -on_geom2
        force_world += force
        torque_world += np.cross(contact.pos - origin, force)
        count += 1
    return rotation.T @ force_world, rotation.T @ torque_world, count


def cop_in_sole(force_n: np.ndarray, torque_nm: np.ndarray) -> np.ndarray:
    """CoP (x, y) [m] in the sole frame of a ground reaction wrench given at the sole origin:
    the point of the sole plane (z = 0) where the horizontal moment vanishes; NaN without load."""
    fz = float(force_n[2])
    if fz < MIN_NORMAL_FORCE_N:
        return np.array([np.nan, np.nan])
    return np.array([-torque_nm[1] / fz, torque_nm[0] / fz])
