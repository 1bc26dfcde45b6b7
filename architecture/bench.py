"""``forethought bench``: episodes in a row, with where the wall time goes.

Shares of an episode's wall time:

* prediction: running skills in the belief world (its physics included);
* physics: stepping the real (simulated) world, measured inside the robot node;
* bus: zenoh round trips between executor and robot node, minus the physics;
* tree and perception: the rest (ticking, skill steps, comparison, belief updates, trace).

All figures come from one run side by side, so they are comparable even on a
noisy shared machine; nothing here is asserted.
"""

from __future__ import annotations

import statistics
import time
from collections import Counter
from collections.abc import Sequence

from forethought.architecture.interfaces.errors import InputError
from forethought.architecture.runner import load_all, local_robot, run_episode


def bench(task: str, embodiment: str, episodes: int, scenario: str = "nominal",
          seed: int = 0, roles: Sequence[str] = ()) -> int:
    if episodes < 1:
        raise InputError(f"--episodes: expected an integer >= 1, got {episodes}")
    t0 = time.perf_counter()
    loaded = load_all(task, embodiment, scenario, roles)
    load_s = time.perf_counter() - t0
    rows = []
    channels: Counter[str] = Counter()
    mapping = ", ".join(f"{r}->{a}" for r, a in sorted(loaded.embodiment.roles.items()))
    print(f"bench: task '{loaded.task.name}' on '{loaded.embodiment.name}' (roles {mapping}), "
          f"scenario '{loaded.scenario.name}', seeds {seed}..{seed + episodes - 1}")
    print(f"  {'seed':>4} {'ok':>3} {'sim s':>7} {'wall s':>7} {'RTF':>6} {'predict':>8} "
          f"{'physics':>8} {'bus':>6} {'tree+':>6} {'surpr':>5}")
    for k in range(episodes):
        s = seed + k
        with local_robot(loaded, s) as (_bus, robot, timed):
            bus0 = getattr(robot, "bus_seconds", 0.0)
            phys0 = timed.seconds
            w0 = time.perf_counter()
            result = run_episode(loaded, robot, seed=s)
            wall = time.perf_counter() - w0
            physics = timed.seconds - phys0
            bus = max(0.0, getattr(robot, "bus_seconds", 0.0) - bus0 - physics)
        predict = result.timings.get("predict", 0.0)
        rest = max(0.0, wall - predict - physics - bus)
        rows.append((result.success, result.sim_time, wall, predict, physics, bus, rest,
                     len(result.surprises)))
        channels.update(f"L{x.level} {x.channel}" for x in result.surprises)
        rtf = result.sim_time / wall if wall else 0.0
        print(f"  {s:>4} {'yes' if result.success else 'NO':>3} {result.sim_time:7.2f} "
              f"{wall:7.2f} {rtf:6.1f} {predict / wall:8.0%} {physics / wall:8.0%} "
              f"{bus / wall:6.0%} {rest / wall:6.0%} {len(result.surprises):5d}", flush=True)
    n = len(rows)
    succ = sum(1 for r in rows if r[0])
    sims = [r[1] for r in rows]
    walls = [r[2] for r in rows]
    total_wall = sum(walls)

    def share(i: int) -> float:
        return sum(r[i] for r in rows) / total_wall if total_wall else 0.0

    print(f"success rate: {succ}/{n} ({succ / n:.0%})")
    print(f"simulated time per episode: median {statistics.median(sims):.2f} s")
    print(f"wall time per episode: median {statistics.median(walls):.2f} s "
          f"(plus {load_s:.2f} s loading and compiling once)")
    print(f"real-time factor: {sum(sims) / total_wall:.1f}x (simulated / wall, all episodes)")
    print(f"wall time shares: prediction {share(3):.0%}, physics {share(4):.0%}, "
          f"bus {share(5):.0%}, tree ticking and perception {share(6):.0%}")
    print(f"surprises: {sum(r[7] for r in rows)} in {n} episodes")
    for channel, count in sorted(channels.items()):
        print(f"  {channel}: {count}")
    return 0 if succ == n else 1
