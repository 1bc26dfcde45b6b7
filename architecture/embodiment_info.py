"""What an embodiment offers: derived capabilities, a printable summary, the limits a
robot node publishes, role remapping."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from forethought.architecture.configcheck import fmt_number
from forethought.architecture.interfaces import ArmSpec, EmbodimentSpec, GripperSpec
from forethought.architecture.interfaces.errors import Diagnostic, EmbodimentError, did_you_mean
from forethought.architecture.interfaces.geometry import max_joint_steps


def derive_capabilities(arms: Sequence[ArmSpec],
                        grippers: Sequence[GripperSpec]) -> frozenset[str]:
    """What an embodiment can do, in the vocabulary of ``SkillSpec.needs``.

    ``arms:N`` and ``arms>=1`` .. ``arms>=N``; ``gripper:<type>`` per gripper
    type; ``tactile`` if there are grippers and every one has tactile links;
    ``wrist_wrench`` if every arm has a wrist force/torque joint.
    """
    caps = {f"arms:{len(arms)}"} | {f"arms>={k}" for k in range(1, len(arms) + 1)}
    caps |= {f"gripper:{g.type}" for g in grippers}
    if grippers and all(g.tactile_links for g in grippers):
        caps.add("tactile")
    if arms and all(a.wrist_joint is not None for a in arms):
        caps.add("wrist_wrench")
    return frozenset(caps)


def embodiment_summary(spec: EmbodimentSpec) -> str:
    """A few lines describing ``spec``, for ``forethought embodiments``."""
    lines = [f"{spec.name}: {spec.description}" if spec.description else spec.name,
             f"  source: {spec.source}"]
    for a in spec.arms:
        wrist = f", wrist F/T at {a.wrist_joint}" if a.wrist_joint else ""
        lines.append(f"  arm {a.name}: {len(a.joints)} joints of model {a.model}, "
                     f"tip {a.tip_frame}{wrist}")
    for g in spec.grippers:
        tactile = f", tactile: {', '.join(g.tactile_links)}" if g.tactile_links else ""
        lines.append(f"  gripper {g.name} on {g.arm}: {g.type}, {len(g.joints)} joints, "
                     f"width {fmt_number(g.min_width)}-{fmt_number(g.max_width)} m, "
                     f"max {fmt_number(g.max_force)} N{tactile}")
        if g.palm_depth is not None and g.finger_reach is not None \
                and g.pad_length is not None and g.finger_width is not None:
            lines.append(f"    fingers (tip frame): palm {g.palm_depth * 1000:.1f} mm behind the "
                         f"grasp point, tips {g.finger_reach * 1000:.1f} mm beyond it, pads "
                         f"{g.pad_length * 1000:.1f} mm long, {g.finger_width * 1000:.1f} mm "
                         "wide")
    lines.append("  roles: " + ", ".join(f"{r} -> {a}" for r, a in spec.roles.items()))
    lines.append("  skills: the registered skills by name" + "".join(
        f", {k} -> {v}" for k, v in spec.skills.items() if k != v))
    if spec.substitutions:
        lines.append("  substitutions: " + "; ".join(
            f"{k} = {' then '.join(v)}" for k, v in spec.substitutions.items()))
    lines.append("  capabilities: " + ", ".join(sorted(spec.capabilities)))
    return "\n".join(lines)


def limits_info(spec: EmbodimentSpec) -> dict[str, Any]:
    """The command limits of ``spec`` as the robot node's ``info`` publishes them (docs/bus.md).

    What the control arbitrator checks each command against, so that a
    client can plan inside them. Per arm, in the order of its ``joints``:
    ``lower``/``upper`` joint positions (rad), ``velocity`` limits (rad/s; a
    commanded ``dq`` may reach ``rate_margin`` times that), ``effort`` (N m)
    and ``max_step`` (rad per control period, the command rate limit,
    ``geometry.max_joint_steps``). Per gripper, keyed by its arm's name:
    ``min_width``/``max_width`` (m), ``max_force`` (N) and ``max_speed`` (m/s
    of the width). Plain floats and lists, ready for JSON.
    """
    c = spec.controller
    return {
        "arms": {
            a.name: {
                "joints": list(a.joints),
                "lower": [float(x) for x in a.lower],
                "upper": [float(x) for x in a.upper],
                "velocity": [float(x) for x in a.velocity_limits],
                "effort": [float(x) for x in a.effort_limits],
                "max_step": list(max_joint_steps(a, c)),
            }
            for a in spec.arms
        },
        "grippers": {
            g.arm: {
                "name": g.name,
                "min_width": float(g.min_width),
                "max_width": float(g.max_width),
                "max_force": float(g.max_force),
                "max_speed": float(g.max_speed),
            }
            for g in spec.grippers
        },
        "rate_margin": float(c.rate_margin),
    }


def with_roles(spec: EmbodimentSpec, items: Sequence[str],
               option: str = "--role") -> EmbodimentSpec:
    """``spec`` with hand roles remapped by ``ROLE=ARM`` items (e.g. ``primary=right``).

    New roles may be added. Every problem (a malformed item, an arm the
    embodiment does not have, with "did you mean") is reported at once as an
    EmbodimentError.
    """
    if not items:
        return spec
    arms = [a.name for a in spec.arms]
    overrides: dict[str, str] = {}
    problems = []
    for item in items:
        role, sep, arm = (part.strip() for part in item.partition("="))
        if not sep or not role or not arm:
            problems.append(f"{option} {item}: expected ROLE=ARM, e.g. primary=right")
        elif arm not in arms:
            problems.append(f"{option} {item}: embodiment '{spec.name}' has no arm "
                            f"'{arm}'{did_you_mean(arm, arms)}; its arms: {', '.join(arms)}")
        else:
            overrides[role] = arm
    if problems:
        raise EmbodimentError("", [Diagnostic("", 0, 0, p) for p in problems])
    return dataclasses.replace(spec, roles={**spec.roles, **overrides})
