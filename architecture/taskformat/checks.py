"""Checks of the state machines themselves: ids, transitions, reachability, termination.

A *machine* is the task's ``<states>`` or one composite's children. State ids
are unique per machine (so ``pick/failed`` and ``failed`` may coexist) and a
transition goes to a state of the same machine; a composite is left through
one of its final states, whose outcome becomes the composite's outcome.

Every problem is reported, and none twice: a transition to an undefined state
is reported once, and states that could only reach a final state through it
are not also blamed for "no path to a final state".
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass

from forethought.architecture.interfaces import SkillSpec
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.taskformat.model import Location, State
from forethought.architecture.taskformat.safe_xml import Reporter
from forethought.architecture.taskformat.values import NAME_RE


@dataclass(frozen=True)
class Machine:
    """One machine to check: its states and where its ``initial`` is written."""

    label: str  # for messages: "<states>" or "composite 'pick'"
    path: str  # "" for the task, "pick" for a composite child of the task
    loc: Location
    initial: str | None
    states: tuple[State, ...]


def composite_outcomes(state: State) -> tuple[str, ...]:
    """Outcomes a composite can end with: those of its final children, in order."""
    seen: list[str] = []
    for child in state.children:
        if child.kind == "final" and child.outcome and child.outcome not in seen:
            seen.append(child.outcome)
    return tuple(seen)


def state_outcomes(state: State, specs: Mapping[str, SkillSpec]) -> tuple[str, ...] | None:
    """Outcomes a state can end with, or ``None`` when unknown (an unknown skill)."""
    if state.kind == "composite":
        # Unknown when a final state's outcome is invalid, or for the childless
        # stand-in of an include that failed (both already reported).
        finals = [c for c in state.children if c.kind == "final"]
        if not state.children or any(f.outcome not in ("success", "failure") for f in finals):
            return None
        return composite_outcomes(state)
    if state.kind == "action":
        spec = specs.get(state.skill or "")
        return None if spec is None else spec.outcomes
    return ()


def check_task_machines(top: Machine, specs: Mapping[str, SkillSpec], reporter: Reporter) -> None:
    """Check ``top`` and every composite below it."""
    if not top.states:
        return  # no <states> (or an empty one): reported by the schema and structure checks
    machines = list(_machines(top))
    where: dict[str, list[str]] = {}
    for m in machines:
        for s in m.states:
            where.setdefault(s.id, []).append(m.path)
    for m in machines:
        _check_machine(m, specs, where, reporter)


def _machines(machine: Machine) -> list[Machine]:
    out = [machine]
    for s in machine.states:
        if s.kind == "composite" and s.children:
            path = f"{machine.path}/{s.id}" if machine.path else s.id
            out.extend(_machines(Machine(f"composite '{s.id}'", path, s.loc, s.initial,
                                         s.children)))
    return out


def _check_machine(m: Machine, specs: Mapping[str, SkillSpec], where: dict[str, list[str]],
                   reporter: Reporter) -> None:
    by_id = _unique_states(m, reporter)
    ids = tuple(by_id)
    initial_ok = m.initial is not None and m.initial in by_id
    if m.initial is not None and not initial_ok:
        reporter.add(m.loc, f"initial state '{m.initial}' of {m.label} is not defined"
                     f"{did_you_mean(m.initial, ids)}; it must name one of its states: "
                     f"{', '.join(ids) or 'none'}")

    # Edges: transitions to defined states; 'open' states have one to an undefined state.
    edges: dict[str, list[str]] = {i: [] for i in ids}
    open_states: set[str] = set()
    for s in by_id.values():
        if s.kind == "final":
            continue
        _check_transitions(m, s, specs, by_id, where, reporter, edges, open_states)
    _check_paths(m, by_id, edges, open_states, initial_ok, reporter)


def _unique_states(m: Machine, reporter: Reporter) -> dict[str, State]:
    """Id -> state of ``m``; a repeated id is reported and the first one kept."""
    by_id: dict[str, State] = {}
    for s in m.states:
        if not s.id:
            continue  # a missing id is reported by the schema
        first = by_id.get(s.id)
        if first is not None:
            reporter.add(s.loc, f"duplicate state id '{s.id}' (first defined at line "
                         f"{first.loc.line}); ids must be unique within {m.label}: rename one")
        else:
            by_id[s.id] = s
    return by_id


def _check_paths(m: Machine, by_id: Mapping[str, State], edges: Mapping[str, list[str]],
                 open_states: set[str], initial_ok: bool, reporter: Reporter) -> None:
    """Every state reachable from the initial one, and every state able to reach a final one."""
    finals = [i for i, s in by_id.items() if s.kind == "final"]
    if not finals:
        reporter.add(m.loc, f"{m.label} has no final state, so it can never end; add "
                     "<final id=\"done\" outcome=\"success\"/> (and one for failure) and "
                     "transitions to them")
    reachable = _closure([m.initial] if initial_ok and m.initial else [], edges)
    # A transition to an unknown state might have led anywhere: reporting the states
    # it leaves unreached would blame one mistake many times.
    if initial_ok and not open_states:
        for i, s in by_id.items():
            if i not in reachable:
                reporter.add(s.loc, f"state '{i}' is unreachable: no transition from the "
                             f"initial state '{m.initial}' leads to it; add a transition to it "
                             "or remove it")
    if not finals:
        return
    reverse: dict[str, list[str]] = {i: [] for i in by_id}
    for src, targets in edges.items():
        for t in targets:
            reverse[t].append(src)
    can_end = _closure(finals + sorted(open_states), reverse)
    for i, s in by_id.items():
        if i in can_end or (initial_ok and not open_states and i not in reachable):
            continue
        loop = sorted(_closure([i], edges))
        reporter.add(s.loc, f"state '{i}' can never reach a final state: its transitions only "
                     f"lead to {', '.join(loop)}; add a transition to a final state of "
                     f"{m.label}")


def _check_transitions(m: Machine, s: State, specs: Mapping[str, SkillSpec],
                       by_id: Mapping[str, State], where: Mapping[str, list[str]],
                       reporter: Reporter, edges: dict[str, list[str]],
                       open_states: set[str]) -> None:
    outcomes = state_outcomes(s, specs)
    what = f"skill '{s.skill}'" if s.kind == "action" else f"composite '{s.id}'"
    seen: dict[str, Location] = {}
    broken = False
    for t in s.transitions:
        if not NAME_RE.fullmatch(t.outcome) or not NAME_RE.fullmatch(t.target):
            broken = True  # a placeholder, or not even names: reported by the schema
            open_states.add(s.id)
            continue
        if t.outcome in seen:
            reporter.add(t.loc, f"state '{s.id}' has two transitions for outcome '{t.outcome}' "
                         f"(the first at line {seen[t.outcome].line}); keep one")
        seen.setdefault(t.outcome, t.loc)
        if outcomes is not None and t.outcome not in outcomes:
            if s.kind == "composite":
                reporter.add(t.loc, f"composite '{s.id}' never ends with outcome '{t.outcome}'"
                             f"{did_you_mean(t.outcome, outcomes)}: its final states give "
                             f"{', '.join(outcomes) or 'nothing'}; remove the transition or "
                             f"add <final outcome=\"{t.outcome}\"/> to the composite")
            else:
                reporter.add(t.loc, f"state '{s.id}': {what} has no outcome '{t.outcome}'"
                             f"{did_you_mean(t.outcome, outcomes)}; its outcomes are "
                             f"{', '.join(outcomes)}")
        targets = [(t.target, "transition")]
        if t.exhausted is not None and NAME_RE.fullmatch(t.exhausted):
            targets.append((t.exhausted, f"exhausted target (after max={t.max})"))
        for target, kind in targets:
            if target in by_id:
                edges[s.id].append(target)
                continue
            reporter.add(t.loc, _undefined_target(m, s, target, tuple(by_id), where, kind))
            # Assume the closest id was meant, so a typo is not also reported as the
            # unreachable or endless states it causes.
            guess = difflib.get_close_matches(target, list(by_id), n=1, cutoff=0.6)
            if guess:
                edges[s.id].append(guess[0])
            else:
                open_states.add(s.id)
    for outcome in () if broken else outcomes or ():
        if outcome not in seen:
            reporter.add(s.loc, f"state '{s.id}' has no transition for outcome '{outcome}' "
                         f"of {what}; add <on outcome=\"{outcome}\" goto=\"...\"/>")


def _undefined_target(m: Machine, s: State, target: str, ids: tuple[str, ...],
                      where: Mapping[str, list[str]], kind: str = "transition") -> str:
    base = f"state '{s.id}': {kind} to undefined state '{target}'"
    elsewhere = [p for p in where.get(target, []) if p != m.path]
    if elsewhere:
        inside = elsewhere[0] or "the task's <states>"
        return (f"{base} of {m.label} ('{target}' is in {inside}); a transition can only go "
                "to a state of the same machine: a composite is left through one of its final "
                "states and the composite's own <on> transitions")
    return f"{base}{did_you_mean(target, ids)}; the states of {m.label} are: {', '.join(ids)}"


def _closure(start: list[str], edges: Mapping[str, list[str]]) -> set[str]:
    seen = set(start)
    todo = list(start)
    while todo:
        for nxt in edges.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen
