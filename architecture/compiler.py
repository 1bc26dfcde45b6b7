"""The compiler: abstract task + embodiment -> an embodiment-specific py_trees tree.

This is where the hardware-independent state machine meets one robot (seed
003 §3.4: "This hardware independent description of the action is
translated to a hardware- or embodiment-specific state machine"). The
compiler

1. checks the task against the embodiment, reporting every problem at once
   (:func:`check`): a skill the embodiment does not implement, an
   implementation that is not registered, a capability the skill needs and the
   robot lacks, a hand role the robot does not map to an arm;
2. builds the tree (:func:`compile_task`): each machine (the task, each
   composite state) becomes a :class:`StateMachine` composite whose children
   are its states; an action state becomes a memory ``Sequence`` of
   ``Predict -> Act -> Perceive`` leaves; a final state a :class:`Final` leaf.

The leaves do no work themselves: they call a :class:`StateRuntime` bound
with :meth:`CompiledTask.bind` (the executor, or a scripted runtime in
tests), so the same tree is printed by ``forethought compile`` and ticked by
``forethought run``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Protocol

import py_trees
from py_trees.common import Status

from forethought.architecture.interfaces import Condition, EmbodimentSpec, SkillSpec
from forethought.architecture.interfaces.errors import (
    CompileError,
    Diagnostic,
    RuntimeFault,
    did_you_mean,
)
from forethought.architecture.reachability import RoleChoice, choose_arms, reach_warnings
from forethought.architecture.taskformat.model import Location, State, Task, Transition
from forethought.architecture.taskformat.values import (
    parse_bool,
    parse_integer,
    parse_number,
    parse_vec3,
)

Outcomes = dict[str, str]


@dataclass(frozen=True)
class CompiledState:
    """One action state resolved for the embodiment."""

    path: str  # tree path, e.g. "pick/grasp"
    state: State
    implementation: str  # registry name of the skill that runs
    spec: SkillSpec
    arm: str | None  # the arm the state's hand role maps to (a multi-hand skill: its first port's)
    #: A multi-hand skill's ports and the distinct arm each maps to, in the spec's order.
    hand_arms: tuple[tuple[str, str], ...] = ()

    @property
    def arms(self) -> tuple[str, ...]:
        """Every arm the state uses: its ports' arms, or its one arm (empty if none)."""
        if self.hand_arms:
            return tuple(arm for _, arm in self.hand_arms)
        return (self.arm,) if self.arm else ()


@dataclass(frozen=True)
class Traversal:
    """How often a bounded transition has been taken in the current run of its machine.

    ``count`` includes this traversal; when ``exhausted`` is true the bound
    ``max`` had been reached (``count == max``) and the machine went to the
    transition's ``exhausted`` target instead of its ``goto``.
    """

    count: int
    max: int
    exhausted: bool


class StateRuntime(Protocol):
    """What the leaves call; the executor implements it."""

    def enter(self, path: str, kind: str, cs: CompiledState | None) -> None: ...

    def predict(self, cs: CompiledState) -> None: ...

    def act_start(self, cs: CompiledState) -> None: ...

    def act_tick(self, cs: CompiledState) -> bool: ...

    def act_halt(self, cs: CompiledState) -> None: ...

    def perceive(self, cs: CompiledState) -> str: ...

    def exit(self, path: str, outcome: str, target: str | None,
             bound: Traversal | None = None) -> None: ...


class _Binding:
    """Shared by every node of one tree: the runtime and the outcome of each state."""

    def __init__(self) -> None:
        self.runtime: StateRuntime | None = None
        self.outcomes: Outcomes = {}

    def rt(self, path: str) -> StateRuntime:
        if self.runtime is None:
            raise RuntimeFault("the tree is not bound to a runtime (call bind() first)", path=path)
        return self.runtime


class _Leaf(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, cs: CompiledState, binding: _Binding) -> None:
        super().__init__(name)
        self.cs = cs
        self.binding = binding


class Predict(_Leaf):
    """Enters the state and predicts its skill in the belief world (one tick)."""

    def update(self) -> Status:
        rt = self.binding.rt(self.cs.path)
        rt.enter(self.cs.path, "action", self.cs)
        rt.predict(self.cs)
        return Status.SUCCESS


class Act(_Leaf):
    """Runs the skill on the robot, one control period per tick."""

    def initialise(self) -> None:
        self.binding.rt(self.cs.path).act_start(self.cs)

    def update(self) -> Status:
        done = self.binding.rt(self.cs.path).act_tick(self.cs)
        return Status.SUCCESS if done else Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.status == Status.RUNNING:
            self.binding.rt(self.cs.path).act_halt(self.cs)


class Perceive(_Leaf):
    """Compares what happened with the prediction and records the state's outcome."""

    def update(self) -> Status:
        outcome = self.binding.rt(self.cs.path).perceive(self.cs)
        self.binding.outcomes[self.cs.path] = outcome
        return Status.SUCCESS


class Final(py_trees.behaviour.Behaviour):
    """A final state: ends its machine with ``outcome``."""

    def __init__(self, name: str, path: str, outcome: str, binding: _Binding) -> None:
        super().__init__(name)
        self.path = path
        self.outcome = outcome
        self.binding = binding

    def update(self) -> Status:
        rt = self.binding.rt(self.path)
        rt.enter(self.path, "final", None)
        self.binding.outcomes[self.path] = self.outcome
        return Status.SUCCESS if self.outcome == "success" else Status.FAILURE


class StateMachine(py_trees.composites.Composite):
    """A composite that runs one child (state) at a time and follows transitions by outcome.

    Ticks the current state's subtree; when it finishes, reads the state's
    outcome and moves to the state its transition names (the next state starts
    on the next tick). A final state ends the machine: SUCCESS for outcome
    ``success``, FAILURE otherwise; the machine's own outcome is recorded under
    its path so that a parent machine can take its transitions.

    A bounded transition (``max``) is counted per run of the machine: the
    counts start at zero whenever the machine is entered, and once a
    transition has been taken ``max`` times its outcome leads to its
    ``exhausted`` target instead.
    """

    def __init__(
        self,
        name: str,
        path: str,
        initial: str,
        states: Mapping[
            str, tuple[py_trees.behaviour.Behaviour, str, Mapping[str, Transition]]],
        binding: _Binding,
    ) -> None:
        super().__init__(name, [node for node, _, _ in states.values()])
        self.path = path
        self.initial = initial
        self.states = dict(states)  # id -> (node, path, transitions outcome -> Transition)
        self.binding = binding
        self.current_id: str | None = None
        self.counts: dict[tuple[str, str], int] = {}  # (state id, outcome) -> traversals

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            for child in self.children:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self.current_id = self.initial
            self.counts = {}
            if self.path:
                self.binding.rt(self.path).enter(self.path, "composite", None)
            self.initialise()
        assert self.current_id is not None
        node, child_path, transitions = self.states[self.current_id]
        self.current_child = node
        yield from node.tick()
        if node.status == Status.RUNNING:
            self.status = Status.RUNNING
            yield self
            return
        outcome = self.binding.outcomes.get(child_path)
        if outcome is None:
            raise RuntimeFault("the state finished without an outcome", path=child_path)
        if isinstance(node, Final):
            # The final state is left with no successor; the machine itself is left by
            # its parent's transition (or, for the task, by the end of the episode).
            self.binding.rt(child_path).exit(child_path, outcome, None)
            self.binding.outcomes[self.path or "/"] = outcome
            self.stop(Status.SUCCESS if outcome == "success" else Status.FAILURE)
            yield self
            return
        transition = transitions.get(outcome)
        if transition is None:
            raise RuntimeFault(f"no transition for outcome '{outcome}'", path=child_path)
        target, bound = self._follow(self.current_id, transition)
        self.binding.rt(child_path).exit(child_path, outcome, target, bound)
        node.stop(Status.INVALID)
        self.current_id = target
        self.status = Status.RUNNING
        yield self

    def _follow(self, state_id: str, t: Transition) -> tuple[str, Traversal | None]:
        """The target of ``t`` from ``state_id``, counting it if it is bounded."""
        if t.max is None or t.exhausted is None:
            return t.target, None
        key = (state_id, t.outcome)
        taken = self.counts.get(key, 0)
        if taken >= t.max:
            return t.exhausted, Traversal(taken, t.max, True)
        self.counts[key] = taken + 1
        return t.target, Traversal(taken + 1, t.max, False)

    def stop(self, new_status: Status = Status.INVALID) -> None:
        if new_status == Status.INVALID:
            self.current_id = None
        super().stop(new_status)


@dataclass
class CompiledTask:
    """The tree for one task on one embodiment."""

    task: Task
    embodiment: EmbodimentSpec
    root: StateMachine
    states: dict[str, CompiledState]
    binding: _Binding = field(repr=False, default_factory=_Binding)
    #: Roles declared arm="any" and the arm the compiler gave each (``embodiment.roles``).
    role_choices: list[RoleChoice] = field(default_factory=list)

    def bind(self, runtime: StateRuntime) -> None:
        self.binding.runtime = runtime
        self.binding.outcomes.clear()

    @property
    def outcomes(self) -> Outcomes:
        return self.binding.outcomes

    def outcome(self) -> str | None:
        """The outcome of the whole task once the root machine has finished."""
        return self.binding.outcomes.get("/")

    def render(self, fmt: str = "ascii") -> str:
        """The tree as py_trees' text rendering (``ascii``).

        DOT and BehaviorTree.CPP XML: :mod:`forethought.architecture.tree_export`
        (``render(compiled, fmt)`` there takes every format).
        """
        if fmt == "ascii":
            return str(py_trees.display.ascii_tree(self.root, show_status=False))
        raise ValueError(f"format: expected 'ascii' here (dot and btcpp: "
                         f"forethought.architecture.tree_export.render), got {fmt!r}")


# --------------------------------------------------------------------------- checks

_ARMS_NEED = re.compile(r"^arms>=(\d+)$")


def _arm_count(embodiment: EmbodimentSpec) -> int:
    return len(embodiment.arms)


def describe_need(need: str, embodiment: EmbodimentSpec) -> str:
    """Human wording of an unmet need, e.g. "needs 2 arms; embodiment 'panda' has 1"."""
    m = _ARMS_NEED.match(need)
    if m:
        return (
            f"needs {m.group(1)} arms (capability '{need}'); embodiment '{embodiment.name}' "
            f"has {_arm_count(embodiment)}"
        )
    if need.startswith("gripper:"):
        kinds: list[str] = sorted({g.type for g in embodiment.grippers}) or ["none"]
        return (
            f"needs a {need.split(':', 1)[1]} gripper; embodiment '{embodiment.name}' "
            f"has {', '.join(kinds)}"
        )
    return f"needs '{need}'; embodiment '{embodiment.name}' does not have it"


def has_capability(need: str, embodiment: EmbodimentSpec) -> bool:
    m = _ARMS_NEED.match(need)
    if m:
        return _arm_count(embodiment) >= int(m.group(1))
    return need in embodiment.capabilities


def _unmet(spec: SkillSpec, embodiment: EmbodimentSpec) -> list[str]:
    return [n for n in sorted(spec.needs) if not has_capability(n, embodiment)]


def _role_arm(state: State, role: str, embodiment: EmbodimentSpec,
              bad: Callable[[str], None]) -> str | None:
    arm = embodiment.roles.get(role)
    if arm is None:
        bad(
            f"state '{state.id}': hand role '{role}' is not mapped to an arm by "
            f"embodiment '{embodiment.name}'{did_you_mean(role, embodiment.roles)}; "
            f"roles: {', '.join(sorted(embodiment.roles)) or 'none'}"
        )
    return arm


def _arm_of(state: State, embodiment: EmbodimentSpec, bad: Callable[[str], None]) -> str | None:
    """The arm the state's hand role maps to (None if the skill takes no hand)."""
    if "hand" not in state.params:
        return None
    return _role_arm(state, str(state.params["hand"]), embodiment, bad)


def _hand_arms(state: State, spec: SkillSpec, embodiment: EmbodimentSpec,
               bad: Callable[[str], None]) -> tuple[tuple[str, str], ...] | None:
    """Each hand port of a multi-hand ``spec`` with its arm; None after reporting a problem.

    Every port's role must map to an arm, and no two ports to the same arm:
    one arm cannot be both hands of a two-hand skill.
    """
    out: list[tuple[str, str]] = []
    for port in spec.hands:
        role = state.params.get(port)
        if role is None:
            return None  # the loader reported the missing hands
        arm = _role_arm(state, str(role), embodiment, bad)
        if arm is None:
            return None
        out.append((port, arm))
    arms = [a for _, a in out]
    for arm in dict.fromkeys(arms):
        ports = [p for p, a in out if a == arm]
        if len(ports) > 1:
            roles = ", ".join(f"{p}='{state.params[p]}'" for p in ports)
            bad(f"state '{state.id}' ({state.skill}): hands {roles} all map to arm '{arm}' on "
                f"embodiment '{embodiment.name}'; each hand of a {len(spec.hands)}-hand skill "
                f"needs an arm of its own (roles: "
                f"{', '.join(f'{r} -> {a}' for r, a in sorted(embodiment.roles.items()))})")
            return None
    return tuple(out)


def substitution_step_id(index: int, skill: str) -> str:
    """The id of step ``index`` (0-based) of a substituted state, e.g. ``"1_place"``."""
    return f"{index + 1}_{skill}"


def _step_value(state: State, spec: SkillSpec, name: str, value: object) -> object:
    """A substitution step's parameter ``name``: ``"$x"`` is the state's ``x``, else a literal.

    Raises KeyError (the state does not give ``x``) or ValueError (a literal
    the parameter's type does not parse), each with the reason.
    """
    if isinstance(value, str) and value.startswith("$"):
        ref = value[1:]
        if ref not in state.params:
            given = ", ".join(state.params) or "none"
            raise KeyError(f"parameter '{name}' = \"{value}\": the state gives no '{ref}' "
                           f"(it gives: {given})")
        return state.params[ref]
    if name == "hand":
        return str(value)
    try:
        ps = spec.param(name)
    except KeyError:
        declared = [p.name for p in spec.params]
        raise KeyError(f"parameter '{name}' is not one of its parameters"
                       f"{did_you_mean(name, declared)} ({', '.join(declared)})") from None
    if not isinstance(value, str) or ps.type in ("str", "object", "marker", "target", "hand"):
        return value
    parse = {"float": parse_number, "int": parse_integer, "bool": parse_bool,
             "vec3": parse_vec3}[ps.type]
    try:
        return parse(value)
    except ValueError as e:
        raise ValueError(f"parameter '{name}' = \"{value}\": {e}") from None


def _check_substitution(
    path: str,
    state: State,
    steps: tuple[str, ...],
    embodiment: EmbodimentSpec,
    specs: Mapping[str, SkillSpec],
    problems: list[Diagnostic],
    resolved: dict[str, CompiledState],
) -> None:
    """Resolve the steps an embodiment runs instead of ``state``'s skill.

    Each step gets the state's parameters that its own spec declares (by
    name; the others keep their defaults) and the state's hand, then the
    parameters the embodiment maps for that step (``substitution_params``:
    ``"$x"`` is the state's ``x``, a hand port too; others are literals). A
    step that needs a parameter the state does not give, a mapping that names
    one it does not have, a skill that is not registered, or a capability the
    robot lacks is an error at the state.
    """
    loc = state.loc
    chain = " -> ".join(steps)
    where = f"state '{state.id}' ({state.skill}, substituted by {chain} on '{embodiment.name}')"
    mappings = embodiment.substitution_params.get(state.skill or "", ())

    def bad(msg: str) -> None:
        d = Diagnostic(loc.file, loc.line, loc.col, f"{where}: {msg}")
        if d not in problems:  # a bad hand role is met by every step that acts with it
            problems.append(d)

    for i, impl in enumerate(steps):
        spec = specs.get(impl)
        if spec is None:
            bad(f"step {i + 1} '{impl}' is not a registered skill{did_you_mean(impl, specs)}")
            continue
        unmet = _unmet(spec, embodiment)
        for need in unmet:
            bad(f"step {i + 1} ({impl}) {describe_need(need, embodiment)}")
        declared = {p.name for p in spec.params}
        params = {p.name: state.params[p.name] for p in spec.params if p.name in state.params}
        mapped = mappings[i] if i < len(mappings) else {}
        broken = False
        for name, value in mapped.items():
            try:
                params[name] = _step_value(state, spec, name, value)
            except (KeyError, ValueError) as e:
                bad(f"step {i + 1} ({impl}): {e.args[0]}")
                broken = True
        if "hand" in params and "hand" not in declared:
            del params["hand"]
        for ps in spec.params:  # the step's choices (the state's skill may have other ones)
            value = params.get(ps.name)
            wrong = ps.choice_error(value) if isinstance(value, str) else None
            if wrong is not None:
                bad(f"step {i + 1} ({impl}): parameter '{ps.name}': {wrong}")
                broken = True
        missing = [p.name for p in spec.params if p.required and p.name not in params]
        for name in missing:
            bad(f"step {i + 1} ({impl}) needs parameter '{name}', which the state does not give")
        step_arm: str | None = None
        if "hand" in params:
            step_arm = _role_arm(state, str(params["hand"]), embodiment, bad)
            broken = broken or step_arm is None
        if unmet or missing or broken:
            continue
        following = (
            substitution_step_id(i + 1, steps[i + 1]) if i + 1 < len(steps) else "done"
        )
        step_state = State(
            id=substitution_step_id(i, impl),
            kind="action",
            loc=loc,
            skill=impl,
            params=params,
            # Success goes on; any other outcome fails the substituted state. Kept in the
            # CompiledState so that a predicted failure of a step skips its action.
            transitions=tuple(
                Transition(o, following if o == "success" else "failed", loc)
                for o in spec.outcomes
            ),
            description=f"step {i + 1} of {state.skill} on {embodiment.name}",
        )
        step_path = f"{path}/{step_state.id}"
        resolved[step_path] = CompiledState(step_path, step_state, impl, spec, step_arm)


def _skill_specs(specs: Mapping[str, SkillSpec] | None) -> Mapping[str, SkillSpec]:
    if specs is not None:
        return specs
    from forethought.skills import registry

    return registry.specs()


def check(
    task: Task, embodiment: EmbodimentSpec, specs: Mapping[str, SkillSpec] | None = None
) -> tuple[list[Diagnostic], dict[str, CompiledState]]:
    """Resolve every action state for ``embodiment``; return (problems, resolved states)."""
    specs = _skill_specs(specs)
    problems: list[Diagnostic] = []
    resolved: dict[str, CompiledState] = {}
    for path, state in task.walk():
        if state.kind != "action" or state.skill is None:
            continue
        loc = state.loc

        def bad(msg: str, loc: Location = loc) -> None:
            problems.append(Diagnostic(loc.file, loc.line, loc.col, msg))

        impl = embodiment.implementation(state.skill)
        steps = embodiment.substitutions.get(state.skill)
        direct = specs.get(impl)
        if steps and (direct is None or _unmet(direct, embodiment)):
            _check_substitution(path, state, steps, embodiment, specs, problems, resolved)
            continue
        if direct is None and state.skill not in embodiment.skills:
            bad(
                f"state '{state.id}': embodiment '{embodiment.name}' has no implementation "
                f"of skill '{state.skill}': no skill of that name is registered"
                f"{did_you_mean(state.skill, specs)}; map it to one in [skills] in "
                f"{embodiment.source}"
            )
            continue
        spec = direct
        if spec is None:
            bad(
                f"state '{state.id}': embodiment '{embodiment.name}' maps skill '{state.skill}' "
                f"to '{impl}', which is not a registered skill{did_you_mean(impl, specs)}"
            )
            continue
        unmet = _unmet(spec, embodiment)
        for need in unmet:
            bad(f"state '{state.id}' ({state.skill}) {describe_need(need, embodiment)}")
        if spec.hands:
            ports = None if unmet else _hand_arms(state, spec, embodiment, bad)
            if ports is not None:
                resolved[path] = CompiledState(path, state, impl, spec, ports[0][1], ports)
            continue
        arm = _arm_of(state, embodiment, bad)
        if not unmet:
            resolved[path] = CompiledState(path, state, impl, spec, arm)
    for cond in (task.success, task.failure):
        if cond is not None:
            problems.extend(_check_condition_hands(cond, task, embodiment))
    return problems, resolved


def _check_condition_hands(
    cond: Condition, task: Task, embodiment: EmbodimentSpec
) -> list[Diagnostic]:
    """Every hand role a task condition names must map to an arm of the embodiment."""
    out: list[Diagnostic] = []
    for c in cond.children:
        out.extend(_check_condition_hands(c, task, embodiment))
    roles = [str(cond.args["hand"])] if "hand" in cond.args else []
    if cond.kind == "contact" and str(cond.args.get("with")) in task.hands:
        roles.append(str(cond.args["with"]))
    for role in roles:
        if role not in embodiment.roles:
            file, line, col = _split_where(cond.where, task.file)
            out.append(Diagnostic(file, line, col, (
                f"<{cond.kind}>: hand role '{role}' is not mapped to an arm by embodiment "
                f"'{embodiment.name}'{did_you_mean(role, embodiment.roles)}; roles: "
                f"{', '.join(sorted(embodiment.roles)) or 'none'}")))
    return out


def _split_where(where: str, default_file: str) -> tuple[str, int, int]:
    """``"FILE:LINE:COL"`` -> its parts (a file name may contain ':')."""
    head, _, col = where.rpartition(":")
    file, _, line = head.rpartition(":")
    if file and line.isdigit() and col.isdigit():
        return file, int(line), int(col)
    return default_file, 0, 0


# --------------------------------------------------------------------------- building


def _arrow(t: Transition) -> str:
    if t.max is not None and t.exhausted is not None:
        return f"{t.outcome}->{t.target} (max {t.max}, then {t.exhausted})"
    return f"{t.outcome}->{t.target}"


def _label(state: State, extra: str = "") -> str:
    arrows = " | ".join(_arrow(t) for t in state.transitions)
    return f"{state.id}{extra} [{arrows}]" if arrows else f"{state.id}{extra}"


def _build_machine(
    name: str,
    path: str,
    initial: str,
    states: tuple[State, ...],
    resolved: Mapping[str, CompiledState],
    binding: _Binding,
) -> StateMachine:
    children: dict[str, tuple[py_trees.behaviour.Behaviour, str, dict[str, Transition]]] = {}
    for s in states:
        spath = f"{path}/{s.id}" if path else s.id
        transitions = {t.outcome: t for t in s.transitions}
        node: py_trees.behaviour.Behaviour
        if s.kind == "final":
            node = Final(f"{s.id} (final: {s.outcome})", spath, str(s.outcome), binding)
        elif s.kind == "composite":
            node = _build_machine(
                _label(s, " (composite)"), spath, str(s.initial), s.children, resolved, binding
            )
        elif spath not in resolved:
            node = _build_substitution(s, spath, resolved, binding)
        else:
            cs = resolved[spath]
            arm = f" @{cs.arm}" if cs.arm else ""
            if cs.hand_arms:
                arm = " @" + " ".join(f"{port}={a}" for port, a in cs.hand_arms)
            node = py_trees.composites.Sequence(
                _label(s, f": {cs.implementation}{arm}"),
                memory=True,
                children=[
                    Predict("Predict", cs, binding),
                    Act("Act", cs, binding),
                    Perceive("Perceive", cs, binding),
                ],
            )
        children[s.id] = (node, spath, transitions)
    return StateMachine(name, path, initial, children, binding)


def _build_substitution(
    state: State, path: str, resolved: Mapping[str, CompiledState], binding: _Binding
) -> StateMachine:
    """A substituted state: its steps in a row; any step's non-success ends it in failure."""
    # _check_substitution adds the steps in order, and dicts keep insertion order.
    steps = [(p, cs) for p, cs in resolved.items() if p.startswith(path + "/")]
    children: list[State] = [cs.state for _, cs in steps]
    children += [
        State(id="done", kind="final", loc=state.loc, outcome="success"),
        State(id="failed", kind="final", loc=state.loc, outcome="failure"),
    ]
    chain = " -> ".join(cs.implementation for _, cs in steps)
    return _build_machine(
        _label(state, f" ({state.skill} substituted: {chain})"),
        path,
        children[0].id,
        tuple(children),
        resolved,
        binding,
    )


def compile_task(
    task: Task,
    embodiment: EmbodimentSpec,
    specs: Mapping[str, SkillSpec] | None = None,
    keep_roles: Collection[str] = (),
) -> CompiledTask:
    """Check ``task`` against ``embodiment`` and build its tree; raise CompileError listing all.

    A hand role the task declares ``arm="any"`` goes to the arm that reaches
    its targets in the task's scene (:func:`reachability.choose_arms`), unless
    it is in ``keep_roles`` (mapped explicitly, e.g. by ``--role``); the
    compiled task's ``embodiment`` carries the resulting roles and
    ``role_choices`` says what was chosen and why.
    """
    choices: list[RoleChoice] = []
    if task.any_hands:
        embodiment, choices = choose_arms(task, embodiment, _skill_specs(specs), keep_roles)
    problems, resolved = check(task, embodiment, specs)
    if problems:
        raise CompileError("", sorted(problems))
    binding = _Binding()
    root = _build_machine(
        f"{task.name} on {embodiment.name}", "", task.initial, task.states, resolved, binding
    )
    return CompiledTask(task, embodiment, root, resolved, binding, choices)


def reachability_warnings(
    compiled: CompiledTask, specs: Mapping[str, SkillSpec] | None = None
) -> list[Diagnostic]:
    """Located warnings for state targets out of reach of their arm (:mod:`.reachability`)."""
    arms: dict[str, str | None] = {}
    for path, cs in compiled.states.items():
        arms[path] = cs.arm
        arms.setdefault(path.rpartition("/")[0], cs.arm)  # a substituted state's steps
    return reach_warnings(compiled.task, compiled.embodiment, arms, _skill_specs(specs))
