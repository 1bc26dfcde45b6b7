"""Contact-triggered centring of the hand on an object (seed 002 §3.2, eq. 11).

Seed 002 (``002_3e540cab92007d31.txt``) adds a reactive phase to the
approach: "The transition between the first and the second phase is triggered
by a contact event", after which the hand performs a local rearrangement
``Δ_j`` relative to the object (the one eq. 11 selects from the contact's
signature), "When this motion is completely executed, the hand starts closing
until the object is grasped."

For a parallel gripper the contact's signature is which finger touched first,
and the rearrangement is a move of the hand along the closing axis toward that
finger while the fingers keep closing gently: the first finger stays on its
contact and the other comes to the object, which is then gripped where it
stands, centred between the pads. (A shift computed from the width at the
first contact and the believed width would need the pads' true separation:
on the Panda the width read with both pads on the object exceeds the
object's width by 1.9 mm for the post but falls 0.2 mm short for the cube.)

The alternative, the coupled fingers pushing the object to the middle, tips a
tall object (a 10 cm post, an 8 cm can) about its far bottom edge: its face
rises against the first pad, the pad's friction presses it onto the table, and
once both pads clamp that friction is locked in, so the arm holds several
newtons less of the hand's weight than a prediction with the object elsewhere
by the vision noise expects (issue 7: nominal wrist-force surprises at the
grasp).

Pure functions of the geometry here; the phase itself is in
:mod:`skills.library.grasp`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin

from forethought.architecture.interfaces import EmbodimentSpec

#: Finger joint displacement (m) used to find which way a finger opens.
_PROBE = 1e-3


def centring_shift(width: float, object_width: float) -> float:
    """How far (m, >= 0) the object can stand off-centre between fingers open to ``width``.

    Parameters
    ----------
    width : float
        Gripper width (m), e.g. the grasp's opening.
    object_width : float
        The object's believed width across the closing axis (m).

    Returns
    -------
    float
        ``max(width - object_width, 0) / 2`` (m): half the gap the fingers
        leave; the farthest the hand follows the first contact (less the slack
        :mod:`skills.library.grasp` adds).
    """
    if not (np.isfinite(width) and np.isfinite(object_width)):
        raise ValueError(f"centring_shift: expected finite widths, got width={width!r}, "
                         f"object_width={object_width!r}")
    return max(float(width) - float(object_width), 0.0) / 2.0


@lru_cache(maxsize=32)
def _sides(urdf: str, tip: str, joints: tuple[str, ...], fingers: tuple[str, ...],
           tactile: tuple[str, ...]) -> tuple[float, ...]:
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()

    def in_tip(q: np.ndarray, link: str) -> np.ndarray:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        m_tip = data.oMf[model.getFrameId(tip)]
        return np.asarray(m_tip.actInv(data.oMf[model.getFrameId(link)].translation))

    q0 = pin.neutral(model)
    out = []
    for link in tactile:
        i = fingers.index(link)
        q1 = q0.copy()
        q1[model.joints[model.getJointId(joints[i])].idx_q] += _PROBE
        dy = float(in_tip(q1, link)[1] - in_tip(q0, link)[1])
        out.append(1.0 if dy > 0.0 else -1.0)
    return tuple(out)


def finger_sides(embodiment: EmbodimentSpec, arm: str) -> np.ndarray:
    """Side (k,) of each tactile finger of ``arm``'s gripper along the tip frame's y axis: ±1.

    A finger opens toward its side (the gripper model of docs/embodiments.md:
    each finger joint grows as its finger opens, along ±y of the tip frame),
    so the side is the sign of the tip-frame y motion of the finger link when
    its joint grows, found with the model file's kinematics. Ordered as the
    gripper's ``tactile_links`` (the order of ``GripperState.tactile``).
    """
    g = embodiment.gripper_of(arm)
    a = embodiment.arm(arm)
    urdf = embodiment.model(a.model).urdf
    return np.array(_sides(str(urdf), a.tip_frame, tuple(g.joints), tuple(g.finger_links),
                           tuple(g.tactile_links)))
