"""bimanual_transport feeds the obstacles it knows or sees to the deflector (seed 004 eq. 15-18).

Fast: the skill runs on the scripted mock robot (joint targets are reached at once)
with dual_panda's kinematics, carrying a box held between the two hands at their home
posture. Three runs of the same carry: no obstacle; a post the belief holds from the
start; the same post unknown to the belief, which vision reports (with its shape and
size, as for an unforeseen obstacle) only from the 15th period on. The deflector gets
the post from the belief at the start, or from the observation in the period it is
first seen; until then the commands are those of the undeflected run.
"""

from __future__ import annotations

import numpy as np
import pytest

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    MarkerSpec,
    ObjectObservation,
    ObjectSpec,
    Pose,
    RobotCommand,
    RobotState,
    SceneSpec,
)
from forethought.architecture.interfaces.mock_robot import MockRobot
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.skills.base import SkillContext, SkillRunner
from forethought.skills.collision import object_obstacle, signed_distance
from forethought.skills.kinematics import kinematics_for
from forethought.skills.library.bimanual_transport import BimanualTransport
from forethought.skills.obstacle_clearance import least_clearance, object_spheres

SEEN_FROM = 15  # the period from which vision reports the unforeseen post
RADIUS = 0.03  # m, of the post


class SeeingLate(MockRobot):
    """The mock robot whose vision reports ``late`` only from step ``SEEN_FROM`` on."""

    def __init__(self, *args: object, late: ObjectObservation | None = None,
                 **kw: object) -> None:
        super().__init__(*args, **kw)  # type: ignore[arg-type]
        self.late = late

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        out = super().step(command, n)
        if self.late is not None and self.steps >= SEEN_FROM:
            self.objects[self.late.name] = self.late
        return out


@pytest.fixture(scope="module")
def setup():
    emb = load_embodiment("dual_panda")
    kin = kinematics_for(emb)
    tips = [kin[a.name].fk(np.asarray(a.home, dtype=float))[0] for a in emb.arms]
    mid = 0.5 * (tips[0] + tips[1])
    length = float(np.linalg.norm(tips[0] - tips[1]))
    box = ObjectSpec("box", "box", (0.05, length, 0.05), 0.5, 1.0, Pose(tuple(mid)))
    goal = MarkerSpec("goal", Pose((mid[0] + 0.08, mid[1], 0.0)))
    # Under the path's middle, its top 15 cm below the box (inside d_max of the path).
    height = float(mid[2]) - 0.025 - 0.15
    post = ObjectSpec("post", "cylinder", (RADIUS, height), 1.0, 0.5,
                      Pose((mid[0] + 0.04, mid[1], 0.5 * height)))
    return emb, kin, box, goal, post, mid


def _run(setup, *, believed: bool, seen_late: bool):
    emb, kin, box, goal, post, _ = setup
    objects = (box, post) if believed else (box,)
    world = SceneWorld(SceneSpec(objects=objects, markers=(goal,)))
    late = ObjectObservation("post", True, post.pose, 0.002, post.shape, post.size) \
        if seen_late else None
    robot = SeeingLate(emb, late=late)
    ctx = SkillContext(arm="left", embodiment=emb, world=world, kinematics=kin,
                       rng=np.random.default_rng(0), path="t/carry",
                       arms={"first": "left", "second": "right"})
    skill = BimanualTransport({"object": "box", "target": "goal", "first": "left",
                               "second": "right", "speed": 0.1}, ctx)
    runner = SkillRunner(skill, robot)
    mids = []
    deflector_at = None
    while True:
        done = robot.steps  # periods stepped before this tick
        result = runner.tick()
        if deflector_at is None and getattr(skill, "deflector", None) is not None:
            deflector_at = done
        if result is not None:
            break
        state = runner.state
        assert state is not None
        mids.append(0.5 * (kin["left"].fk(state.arms["left"].q)[0]
                           + kin["right"].fk(state.arms["right"].q)[0]))
    return skill, result, robot.commands, np.array(mids), deflector_at


def _q(cmd: RobotCommand | None) -> np.ndarray:
    assert cmd is not None
    return np.concatenate([cmd.arms["left"].q, cmd.arms["right"].q])


def test_transport_deflects_around_believed_and_late_seen_obstacles(setup):
    _, _, _, _, post, mid = setup
    ob = object_obstacle("post", post.shape, post.size, post.pose.position,
                         post.pose.orientation)
    free = _run(setup, believed=False, seen_late=False)
    known = _run(setup, believed=True, seen_late=False)
    late = _run(setup, believed=False, seen_late=True)
    for _skill, result, *_ in (free, known, late):
        assert result.outcome == "success", result.message
    # No obstacle: no deflector, no clearance signal.
    assert free[0].deflector is None and "clearance" not in free[1].signals
    # Believed: the deflector has the post from the first period.
    assert known[4] == 0 and len(known[0].deflector.obstacles) == 1
    # Seen late: undeflected until vision reports it, then deflected.
    assert late[4] == SEEN_FROM, late[4]
    n = SEEN_FROM - 1
    np.testing.assert_array_equal(np.array([_q(c) for c in free[2][:n]]),
                                  np.array([_q(c) for c in late[2][:n]]))
    assert np.abs(_q(free[2][SEEN_FROM + 10]) - _q(late[2][SEEN_FROM + 10])).max() > 1e-4
    # Deflected: the carried point leaves the undeflected path sideways (seed 004 eq. 18:
    # along n x m, n up from the post, m the motion along +x: +-y), and comes back.
    k = min(len(free[3]), len(known[3]), len(late[3]))
    for run in (known, late):
        dev = run[3][:k] - free[3][:k]
        i = int(np.argmax(np.linalg.norm(dev, axis=1)))
        assert np.linalg.norm(dev[i]) > 0.01, dev[i]
        assert abs(dev[i][1]) > 0.9 * np.linalg.norm(dev[i]), dev[i]
        goal = mid[:2] + np.array([0.08, 0.0])
        assert np.linalg.norm(run[3][-1][:2] - goal) < 0.01
    assert np.abs(late[3][:SEEN_FROM] - free[3][:SEEN_FROM]).max() == 0.0
    # The clearance signal: arms and object spheres against the post, a lower bound.
    centre = float(np.min(signed_distance(known[3], np.zeros(len(known[3])), ob)))
    for skill, result, *_ in (known, late):
        c = result.signals["clearance"]
        assert 0.0 < c < centre, (c, centre)
        assert skill.nearest == "post"


def test_object_spheres_contain_the_object_and_clearance_picks_the_nearest():
    c, r = object_spheres("box", (0.06, 0.30, 0.08))
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, size=(500, 3)) * [0.03, 0.15, 0.04]
    inside = np.min(np.linalg.norm(pts[:, None, :] - c[None], axis=2) - r[None], axis=1)
    assert np.all(inside <= 1e-9)
    obs = {"near": object_obstacle("near", "sphere", (0.05,), (0.3, 0.0, 0.0), (0, 0, 0, 1)),
           "far": object_obstacle("far", "box", (0.1, 0.1, 0.1), (0.0, 1.0, 0.0), (0, 0, 0, 1))}
    d, name = least_clearance(c, r, obs)
    assert name == "near" and 0.0 < d < 0.3 - 0.05 - 0.03
    with pytest.raises(ValueError, match="shape"):
        object_spheres("torus", (0.1,))
