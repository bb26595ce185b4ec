"""What the skin is made for, as checks a command makes before it starts: the poses (the human
pose envelope, with a small tolerance) and the memory a skin of n nodes takes.

Pure numerics: the caller compares :func:`estimate_bytes` with the memory available
(:func:`animajaw.memory.require_memory`) and reports :func:`pose_problem` as its own error.
"""

from __future__ import annotations

import math

import numpy as np

from animajaw.checks import Range
from animajaw.kinematics.envelope import physiological_for

#: Memory of the face, one skin model and one solver (Newton's Hessian and preconditioner), per
#: skin node: 8-9 kB measured at 2,000-30,000 nodes; 12 kB leaves the margin of an estimate.
BYTES_PER_NODE = 12_000
#: Bytes a kept frame takes per skin node (simulate keeps every frame: positions of the skin
#: and the inner layer, the bending and tissue targets, then the stacked copies the .npz writer
#: makes).
FRAME_BYTES_PER_NODE = 2 * (6 * 8) + 2 * (3 * 8) + 2 * (6 * 8)
#: What the commands accept for the skin's bending modulus (a skin up to about 10 mm thick) and
#: tissue stiffness (``SkinParams``; 0 leaves the term out)
BEND_MODULUS = Range(0.0, 0.1, "N m")
TISSUE_STIFFNESS = Range(0.0, 1e8, "N/m^3")
#: How far outside the human envelope a pose may be (a read-back's overshoot and noise, rounding):
#: 2 degrees of hinge, 2 mm of lateral shift or throat.
TOLERANCE = (math.radians(2.0), 2e-3, 2e-3, 2e-3)
#: The envelope the skin is tested over (hinge, lateral shift narrowing with opening, throat);
#: a hinge-only rig's jaw does not translate, so the condylar path is not bounded here.
ENVELOPE = physiological_for(False)


def estimate_bytes(n_nodes: int, simulators: int = 1, frames_kept: int = 0) -> int:
    """Memory of ``simulators`` skins of ``n_nodes`` nodes, keeping ``frames_kept`` frames."""
    return int(n_nodes * (BYTES_PER_NODE * max(1, simulators) + FRAME_BYTES_PER_NODE * frames_kept))


def pose_problem(rows) -> tuple[int, str] | None:
    """The first pose row ``[hinge_rad, tx_m, ty_m, tz_m, throat_up_m, throat_forward_m]`` the
    skin is not made for (not finite, or outside :data:`ENVELOPE` by more than
    :data:`TOLERANCE`), as (index, what was expected); None if all are."""
    p = np.asarray(rows, dtype=float).reshape(-1, 6)
    env = ENVELOPE
    hinge, lateral, up, fwd = p[:, 0], p[:, 1], p[:, 4], p[:, 5]
    bad = ~np.all(np.isfinite(p), axis=1)
    with np.errstate(invalid="ignore"):
        x_lo, x_hi = env.lateral_bounds(np.clip(hinge, *env.hinge_rad))
        th, tx, tt, _ = TOLERANCE
        bad |= (hinge < env.hinge_rad[0] - th) | (hinge > env.hinge_rad[1] + th)
        bad |= (lateral < x_lo - tx) | (lateral > x_hi + tx)
        bad |= (up < env.throat_up_m[0] - tt) | (up > env.throat_up_m[1] + tt)
        bad |= (fwd < env.throat_forward_m[0] - tt) | (fwd > env.throat_forward_m[1] + tt)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    h_lo, h_hi = (math.degrees(v) for v in env.hinge_rad)
    return i, (f"a pose inside the jaw's envelope the skin is made for (hinge {h_lo:g}..{h_hi:g} deg, lateral shift up to "
               f"{env.lateral_m[1] * 1e3:g} mm closed and {env.lateral_open_m[1] * 1e3:g} mm open, "
               f"throat {env.throat_up_m[0] * 1e3:g}..{env.throat_up_m[1] * 1e3:g} mm up and "
               f"{env.throat_forward_m[0] * 1e3:g}..{env.throat_forward_m[1] * 1e3:g} mm forward)")
