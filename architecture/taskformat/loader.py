"""Task file -> :class:`~architecture.taskformat.model.Task`, collecting every problem.

The loader runs, in one pass over a file (and the files it includes):

1. the safe parse (:mod:`.safe_xml`): size, encoding, DTD, depth, well-formedness;
   a file that fails here cannot be read further and gets only that error;
2. the format version: a file of another version gets one message;
3. the XSD (:mod:`.schema`): structure and lexical form of attributes;
4. the semantic build: scene and hands (:mod:`.scene`), states with their typed
   skill parameters (this module), conditions (:mod:`.conditions`);
5. the machine checks (:mod:`.checks`): ids, transitions, reachability.

Steps 3 to 5 all run, even when the schema finds errors, so that a file with
several different mistakes gets each reported (best effort on whatever parsed).
Problems the semantic build finds that the XSD also catches are "covered" and
dropped when the XSD reported, so each mistake is reported once.
"""

from __future__ import annotations

import difflib
import inspect
import re
import stat
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from forethought.architecture.interfaces import REQUIRED, ParamSpec, SkillSpec
from forethought.architecture.interfaces.errors import Diagnostic, TaskFormatError, did_you_mean
from forethought.architecture.taskformat import schema
from forethought.architecture.taskformat.checks import Machine, check_task_machines
from forethought.architecture.taskformat.conditions import ConditionParser, child_elements
from forethought.architecture.taskformat.model import (
    DEFAULT_SURPRISE_POLICY,
    FORMAT_VERSION,
    SURPRISE_POLICIES,
    Location,
    State,
    Task,
    Transition,
)
from forethought.architecture.taskformat.safe_xml import (
    MAX_BYTES,
    Report,
    Reporter,
    SafeDocument,
    parse_safe,
)
from forethought.architecture.taskformat.scene import FAILED, Reader, SceneReader
from forethought.architecture.taskformat.values import (
    Names,
    parse_bool,
    parse_integer,
    parse_number,
    parse_vec3,
    short,
)

HAND_PARAM = "hand"  # the skill parameter the <state hand="..."> attribute sets


# --------------------------------------------------------------------------- reading files


def read_task_bytes(path: str | Path, filename: str) -> bytes:
    """The bytes of a task file, refusing large files before reading them."""
    p = Path(path)
    try:
        info = p.stat()
        if not stat.S_ISREG(info.st_mode):
            # Opening a FIFO would block until someone writes to it.
            kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise _single(filename, 1, 1, f"cannot read the task file: it is {kind}")
        size = info.st_size
        if size > MAX_BYTES:
            raise _single(filename, 1, 1, f"file is {size} bytes; task files are limited to "
                          f"{MAX_BYTES} bytes (1 MiB)")
        with p.open("rb") as f:
            return f.read(MAX_BYTES + 1)
    except OSError as e:
        raise _single(filename, 0, 0, f"cannot read the task file: {e.strerror or e}") from None


def _single(filename: str, line: int, col: int, message: str) -> TaskFormatError:
    return TaskFormatError("", [Diagnostic(filename, line, col, message)])


# --------------------------------------------------------------------------- the build


@dataclass
class _Load:
    """State shared by every file of one load (the task and what it includes)."""

    specs: Mapping[str, SkillSpec]
    reporter: Reporter
    root_dir: Path


class _Builder(Reader):
    """Builds the state machines of one document; reports into the shared :class:`_Load`."""

    def __init__(self, doc: SafeDocument, load: _Load, names: Names,
                 stack: tuple[Path, ...]) -> None:
        super().__init__(doc, load.reporter)
        self.load = load
        self.names = names
        self.stack = stack  # resolved paths of the include chain, for cycles

    # ------------------------------------------------------------ states

    def machine(self, container: Any) -> tuple[State, ...]:
        """The states among ``container``'s children (``<states>`` or a composite)."""
        states: list[State] = []
        for el in child_elements(container):
            built: State | None = None
            if el.tag == "state":
                built = self.action(el)
            elif el.tag == "composite":
                built = self.composite(el)
            elif el.tag == "final":
                built = self.final(el)
            elif el.tag == "include":
                built = self.include(el)
            if built is not None:
                states.append(built)
        return tuple(states)

    def transitions(self, el: Any) -> tuple[Transition, ...]:
        """The ``<on>`` children; broken or misplaced ones become placeholders.

        A placeholder (empty outcome and target) stands for a transition that
        may have been meant there, so that the checks do not also report the
        outcome it leaves uncovered or the states it leaves unreached.
        """
        out = []
        allowed = schema.allowed_children(el.tag)
        for on in child_elements(el):
            if on.tag != "on":
                if on.tag not in allowed:  # misplaced (reported): maybe a mangled <on>
                    out.append(Transition("", "", self.doc.loc(on)))
                continue
            outcome, target = on.get("outcome"), on.get("goto")
            if outcome is None or target is None:
                self.error(on, "<on> needs the attributes 'outcome' and 'goto'", True)
                out.append(Transition("", "", self.doc.loc(on)))
                continue
            bound, exhausted = self._bound(on)
            out.append(Transition(outcome, target, self.doc.loc(on), bound, exhausted))
        return tuple(out)

    def _bound(self, on: Any) -> tuple[int | None, str | None]:
        """The ``max`` and ``exhausted`` of an ``<on>``: both or neither (else reported)."""
        text, exhausted = on.get("max"), on.get("exhausted")
        bound: int | None = None
        if text is not None:
            try:
                bound = parse_integer(text)
            except ValueError as e:
                self.error(on, f"<on> attribute 'max': {e}", True)
            else:
                if bound < 1:
                    self.error(on, f"<on> attribute 'max': '{short(text)}' is not valid; "
                               "expected an integer of at least 1, such as 3", True)
                    bound = None
        if text is not None and exhausted is None:
            self.error(on, f"<on outcome=\"{short(on.get('outcome') or '')}\" max=...> needs "
                       "the attribute 'exhausted': the state to go to once the transition has "
                       "been taken 'max' times")
        if exhausted is not None and text is None:
            self.error(on, "<on> attribute 'exhausted' needs 'max' (how many times the "
                       "transition may be taken before 'exhausted' applies); add max=\"3\" "
                       "or remove exhausted")
        if text is None or exhausted is None:
            return None, None
        return bound, exhausted

    def description(self, el: Any) -> str:
        for d in child_elements(el):
            if d.tag == "description":
                return inspect.cleandoc(d.text or "")
        return ""

    def final(self, el: Any) -> State:
        outcome = self.attr(el, "outcome")
        if outcome is not FAILED and outcome not in ("success", "failure"):
            self.error(el, f"<final> attribute 'outcome': '{short(outcome)}' must be success "
                       "or failure", True)
        return State(id=el.get("id", ""), kind="final", loc=self.doc.loc(el),
                     outcome=None if outcome is FAILED else outcome)

    def composite(self, el: Any) -> State:
        if el.get("id") is None or el.get("initial") is None:
            self.error(el, "<composite> needs the attributes 'id' and 'initial'", True)
        return State(id=el.get("id", ""), kind="composite", loc=self.doc.loc(el),
                     transitions=self.transitions(el), initial=el.get("initial"),
                     children=self.machine(el), description=self.description(el))

    def action(self, el: Any) -> State:
        sid = el.get("id", "")
        skill = el.get("skill")
        if not sid or skill is None:
            self.error(el, "<state> needs the attributes 'id' and 'skill'", True)
        spec = self.load.specs.get(skill) if skill is not None else None
        if skill is not None and spec is None:
            known = sorted(self.load.specs)
            self.error(el, f"state '{sid}': unknown skill '{short(skill)}'"
                       f"{did_you_mean(skill, known)}; known skills: "
                       f"{', '.join(known) or 'none (no skills are registered)'}")
        params, locs = self.params(el, sid, spec)
        policy = el.get("on_surprise", DEFAULT_SURPRISE_POLICY)
        if policy not in SURPRISE_POLICIES:
            self.error(el, f"state '{sid}': on_surprise '{short(policy)}' is not a surprise "
                       f"policy{did_you_mean(policy, SURPRISE_POLICIES)}; expected one of "
                       f"{', '.join(SURPRISE_POLICIES)}", True)
            policy = DEFAULT_SURPRISE_POLICY
        return State(id=sid, kind="action", loc=self.doc.loc(el), skill=skill, params=params,
                     param_locs=locs, transitions=self.transitions(el),
                     description=self.description(el), on_surprise=policy)

    def params(self, el: Any, sid: str,
               spec: SkillSpec | None) -> tuple[dict[str, Any], dict[str, Location]]:
        given: dict[str, Any] = {}
        for p in child_elements(el):
            if p.tag != "param":
                continue
            name, value = p.get("name"), p.get("value")
            if name is None or value is None:
                self.error(p, "<param> needs the attributes 'name' and 'value'", True)
                continue
            if name in given:
                self.error(p, f"state '{sid}': parameter '{name}' is given twice (first at "
                           f"line {self.doc.loc(given[name]).line}); keep one")
                continue
            given[name] = p
        hand = el.get("hand")
        if spec is None:  # unknown skill: keep the raw values, check the hand roles only
            for role in ([hand] if hand is not None else []) + (el.get("hands") or "").split():
                self._check_name(el, sid, HAND_PARAM, "hand", role)
            return ({n: p.get("value") for n, p in given.items()},
                    {n: self.doc.loc(p) for n, p in given.items()})
        values, locs = self._typed_params(el, sid, spec, given, hand)
        if spec.hands:
            for port, role in self._hand_ports(el, sid, spec, hand).items():
                values[port], locs[port] = role, self.doc.loc(el)
        elif el.get("hands") is not None:
            self.error(el, f"state '{sid}': skill '{spec.name}' uses one hand; write "
                       f"hand=\"...\" instead of hands=\"{short(el.get('hands'))}\"")
        return values, locs

    def _hand_ports(self, el: Any, sid: str, spec: SkillSpec,
                    hand: str | None) -> dict[str, str]:
        """The hand role of each of a multi-hand skill's ports, from ``hands="a b"``."""
        ports = spec.hands
        example = " ".join(f"<{p}>" for p in ports)
        where = f"state '{sid}': skill '{spec.name}' uses {len(ports)} hands ({', '.join(ports)})"
        text = el.get("hands")
        if text is None:
            instead = f" instead of hand=\"{short(hand)}\"" if hand is not None else ""
            self.error(el, f"{where}: name one hand role for each with hands=\"{example}\""
                       f"{instead}")
            return {}
        if hand is not None:
            self.error(el, f"{where}: give its hands as hands=\"{example}\" only; remove "
                       f"hand=\"{short(hand)}\"")
        roles = text.split()
        if len(roles) != len(ports):
            self.error(el, f"{where}: hands=\"{short(text)}\" names {len(roles)} role(s); "
                       f"expected {len(ports)}, in this order: hands=\"{example}\"", True)
            return {}
        out: dict[str, str] = {}
        for port, role in zip(ports, roles, strict=True):
            if role in out.values():
                self.error(el, f"{where}: hand role '{role}' is given for two ports; each "
                           "port needs a hand of its own")
                return {}
            if self._check_name(el, sid, HAND_PARAM, "hand", role):
                out[port] = role
        return out if len(out) == len(ports) else {}

    def _typed_params(self, el: Any, sid: str, spec: SkillSpec, given: dict[str, Any],
                      hand: str | None) -> tuple[dict[str, Any], dict[str, Location]]:
        declared = {p.name: p for p in spec.params}
        values: dict[str, Any] = {}
        locs: dict[str, Location] = {}
        where = f"state '{sid}': skill '{spec.name}'"
        guessed: set[str] = set()  # misspelled names: not also reported as missing
        for name, p in given.items():
            ps = declared.get(name)
            if ps is None:
                others = [n for n in declared if n != HAND_PARAM]
                guessed.update(difflib.get_close_matches(name, others, n=1, cutoff=0.6))
                self.error(p, f"{where} has no parameter '{short(name)}'"
                           f"{did_you_mean(name, others)}; its parameters are: "
                           f"{', '.join(others) or 'none'}")
            elif name == HAND_PARAM:
                self.error(p, f"{where}: give the hand as the state's attribute "
                           f"hand=\"{short(p.get('value'))}\", not as a <param>")
            else:
                value = self._typed(p, sid, spec, ps, p.get("value"))
                if value is not FAILED:
                    values[name], locs[name] = value, self.doc.loc(p)
        if HAND_PARAM in declared:
            role = hand if hand is not None else declared[HAND_PARAM].default
            if role is REQUIRED:
                self.error(el, f"{where} needs a hand: add hand=\"primary\" (a declared role)")
            elif self._check_name(el, sid, HAND_PARAM, "hand", str(role), default=hand is None):
                values[HAND_PARAM], locs[HAND_PARAM] = str(role), self.doc.loc(el)
        elif hand is not None:
            self.error(el, f"{where} takes no hand; remove the attribute hand=\"{short(hand)}\"")
        for ps in spec.params:
            if ps.name in given or ps.name == HAND_PARAM:
                continue
            if ps.required and ps.name not in guessed:
                doc = f", {ps.doc}" if ps.doc else ""
                self.error(el, f"{where} needs the parameter '{ps.name}'{doc}; add "
                           f"<param name=\"{ps.name}\" value=\"...\"/>")
            elif not ps.required:
                values[ps.name], locs[ps.name] = _default(ps), self.doc.loc(el)
        order = [ps.name for ps in spec.params if ps.name in values]  # the spec's order
        return {n: values[n] for n in order}, {n: locs[n] for n in order}

    def _typed(self, p: Any, sid: str, spec: SkillSpec, ps: ParamSpec, text: str) -> Any:
        where = f"state '{sid}': parameter '{ps.name}' of skill '{spec.name}'"
        unit = f" {ps.unit}" if ps.unit else ""
        try:
            value: Any
            if ps.type == "float":
                value = parse_number(text)
            elif ps.type == "int":
                value = parse_integer(text)
            elif ps.type == "bool":
                value = parse_bool(text)
            elif ps.type == "vec3":
                value = parse_vec3(text)
            else:
                value = text.strip() if ps.type != "str" else text
        except ValueError as e:
            self.error(p, f"{where}{f' (in{unit})' if unit else ''}: {e}")
            return FAILED
        if ps.type in ("object", "marker", "target", "hand"):
            ok = self._check_name(p, sid, ps.name, ps.type, value, spec=spec)
            return value if ok else FAILED
        if ps.choices and value not in ps.choices:
            self.error(p, f"{where}: '{short(value)}' is not one of its values: "
                       f"{', '.join(ps.choices)}{did_you_mean(value, ps.choices)}")
            return FAILED
        if ps.type in ("float", "int"):
            if ps.minimum is not None and value < ps.minimum:
                self.error(p, f"{where} is {value:g}{unit}, below its minimum "
                           f"{ps.minimum:g}{unit}; use a value of at least {ps.minimum:g}")
                return FAILED
            if ps.maximum is not None and value > ps.maximum:
                self.error(p, f"{where} is {value:g}{unit}, above its maximum "
                           f"{ps.maximum:g}{unit}; use a value of at most {ps.maximum:g}")
                return FAILED
        return value

    def _check_name(self, el: Any, sid: str, param: str, kind: str, value: str,
                    spec: SkillSpec | None = None, default: bool = False) -> bool:
        check = {"object": self.names.object_error, "marker": self.names.marker_error,
                 "target": self.names.target_error, "hand": self.names.hand_error}[kind]
        message = check(value)
        if message is None:
            return True
        if kind == "hand" and param == HAND_PARAM:
            how = " (the skill's default; add a hand attribute)" if default else ""
            self.error(el, f"state '{sid}': {message}{how}")
        else:
            skill = f" of skill '{spec.name}'" if spec else ""
            self.error(el, f"state '{sid}': parameter '{param}'{skill}: {message}")
        return False

    # ------------------------------------------------------------ includes

    def include(self, el: Any) -> State | None:
        href = el.get("href")
        if href is None:
            self.error(el, "<include> needs the attribute 'href'", True)
            return None
        built = self._included(el, href)
        if built is None:
            # A stand-in without children, so that the failed include is reported once
            # and not also as the undefined state its neighbours name (see checks.py).
            return State(id=el.get("id", ""), kind="composite", loc=self.doc.loc(el),
                         transitions=self.transitions(el))
        return built

    def _included(self, el: Any, href: str) -> State | None:
        target = self._resolve(el, href)
        if target is None:
            return None
        if target in self.stack:
            chain = " -> ".join(p.name for p in (*self.stack, target))
            self.error(el, f"include cycle: {chain}; a composite cannot include itself, "
                       "directly or through other files")
            return None
        filename = _display_name(self.doc.filename, href)
        try:
            doc = parse_safe(read_task_bytes(target, filename), filename)
        except TaskFormatError as e:
            for d in e.diagnostics:
                self.load.reporter.add(Location(d.file, d.line, d.col), d.message)
            self.error(el, f"the included file '{short(href)}' cannot be read (see its errors)")
            return None
        root = doc.root
        if root.tag != "composite":
            self.error(el, f"'{short(href)}' holds <{short(str(root.tag))}>, not a composite; "
                       "an included file's root element is <composite format=\"1\" id=... "
                       "initial=...>")
            return None
        if not _check_version(doc, self.load.reporter):
            return None
        args = self._arguments(el, doc, href)
        if args is None:  # a childless stand-in under the right id: reported once
            return State(id=el.get("id") or root.get("id", ""), kind="composite",
                         loc=self.doc.loc(el), transitions=self.transitions(el))
        load = self.load
        if args:
            given = ", ".join(f"{k}={short(v, 20)}" for k, v in args.items())
            where = f"{el.get('id') or root.get('id', '')}"
            load = _Load(self.load.specs, _InFragment(self.load.reporter.reports, filename,
                         f" (in '{where}', included at {self.doc.loc(el)} with {given})"),
                         self.load.root_dir)
        schema.validate(doc, load.reporter)
        schema.check_structure(doc, load.reporter)
        sub = _Builder(doc, load, self.names, (*self.stack, target))
        for on in child_elements(root):
            if on.tag == "on":
                sub.error(on, "an included composite has no transitions of its own; put the "
                          "<on> elements inside the <include>", True)
        sid = el.get("id") or root.get("id", "")
        return State(id=sid, kind="composite", loc=self.doc.loc(el),
                     transitions=self.transitions(el), initial=root.get("initial"),
                     children=sub.machine(root), description=sub.description(root))

    def _arguments(self, el: Any, doc: SafeDocument, href: str) -> dict[str, str] | None:
        """Check the ``<arg>`` of an include against the fragment's; substitute them.

        Returns the arguments (name -> value, defaults filled in), or ``None``
        after reporting a problem (the include is then left out, so that its
        unsubstituted ``${...}`` are not blamed again).
        """
        declared: dict[str, Any] = {}
        for d in child_elements(doc.root):
            if d.tag == "arg" and d.get("name") is not None:
                if d.get("name") in declared:
                    self.load.reporter.add(doc.loc(d), f"argument '{d.get('name')}' is "
                                           "declared twice; keep one")
                declared.setdefault(d.get("name"), d)
        given: dict[str, str] = {}
        ok = True
        for a in child_elements(el):
            name, value = a.get("name"), a.get("value")
            if a.tag != "arg" or name is None or value is None:
                continue  # not an argument, or one the schema reports
            if name in given:
                self.error(a, f"<include href='{short(href)}'>: argument '{name}' is given "
                           "twice; keep one")
                ok = False
            elif name not in declared:
                known = tuple(declared)
                self.error(a, f"<include href='{short(href)}'>: the fragment has no argument "
                           f"'{short(name)}'{did_you_mean(name, known)}; its arguments are: "
                           f"{', '.join(known) or 'none'}")
                ok = False
            given[name] = value
        for name, d in declared.items():
            if name not in given and d.get("default") is not None:
                given[name] = d.get("default")
            elif name not in given:
                self.error(el, f"<include href='{short(href)}'>: the fragment needs the "
                           f"argument '{name}'; add <arg name=\"{name}\" value=\"...\"/>")
                ok = False
        if not ok:
            return None
        args = {n: v for n, v in given.items() if n in declared}
        return args if substitute(doc, args, self.load.reporter) else None

    def _resolve(self, el: Any, href: str) -> Path | None:
        if "://" in href or href.startswith(("/", "\\")) or Path(href).is_absolute():
            self.error(el, f"<include href='{short(href)}'>: href must be a relative path to "
                       "a file next to (or below) the task file; URLs and absolute paths are "
                       "not allowed")
            return None
        target = (Path(self.doc.filename).parent / href).resolve()
        if not target.is_relative_to(self.load.root_dir):
            self.error(el, f"<include href='{short(href)}'>: the file is outside the task's "
                       f"directory {self.load.root_dir}; includes may not leave it")
            return None
        if not target.is_file():
            self.error(el, f"<include href='{short(href)}'>: no such file ({target})")
            return None
        return target


_REFERENCE_RE = re.compile(r"\$(\$|\{([^}]*)\}?)")


def substitute(doc: SafeDocument, args: Mapping[str, str], reporter: Reporter) -> bool:
    """Replace ``${name}`` by ``args[name]`` in every attribute value of a fragment.

    ``$$`` stands for one ``$``. The root's ``<arg>`` declarations are left
    as they are. A reference to an undeclared argument, or an unclosed
    ``${``, is reported at its element; returns ``False`` if there was one.
    """
    ok = True
    skip = {d for d in child_elements(doc.root) if d.tag == "arg"}
    for element in doc.root.iter():
        if not isinstance(element.tag, str) or element in skip:
            continue
        for attr, text in element.attrib.items():
            if "$" not in text:
                continue
            new, problems = substitute_text(text, args)
            element.set(attr, new)
            for message in problems:
                reporter.add(doc.loc(element), f"<{element.tag}> attribute '{attr}': {message}")
                ok = False
    return ok


def substitute_text(text: str, args: Mapping[str, str]) -> tuple[str, list[str]]:
    """``text`` with its ``${name}`` replaced from ``args`` (``$$`` is ``$``), and the problems."""
    problems: list[str] = []

    def value(m: re.Match[str]) -> str:
        if m.group(1) == "$":
            return "$"
        name = m.group(2)
        if not m.group(1).endswith("}"):
            problems.append("'${' is not closed; write ${name}, or $$ for a '$'")
            return m.group(0)
        if name not in args:
            problems.append(f"'${{{short(name)}}}' is not an argument of this fragment"
                            f"{did_you_mean(name, args)}; declared: {', '.join(args) or 'none'} "
                            f"(declare it with <arg name=\"{short(name)}\"/> at the top of the "
                            "fragment)")
            return m.group(0)
        return args[name]

    return _REFERENCE_RE.sub(value, text), problems


class _InFragment(Reporter):
    """The load's reporter, adding which include of a fragment a problem in it comes from."""

    def __init__(self, reports: list[Report], file: str, context: str) -> None:
        super().__init__(reports)
        self.file = file
        self.context = context

    def add(self, loc: Location, message: str, covered: bool = False, schema: bool = False,
            content: bool = False) -> None:
        if loc.file == self.file:
            message += self.context
        super().add(loc, message, covered, schema, content)


def _display_name(including: str, href: str) -> str:
    """How diagnostics name an included file: as written, next to the file including it."""
    return str(Path(including).parent / href)


def _default(ps: ParamSpec) -> Any:
    if ps.type == "vec3":
        try:
            x, y, z = ps.default
            return (float(x), float(y), float(z))
        except (TypeError, ValueError):
            return ps.default
    return ps.default


def _check_version(doc: SafeDocument, reporter: Reporter) -> bool:
    """Report an unsupported format version; ``False`` if the file cannot be read as v1."""
    fmt = doc.root.get("format")
    if fmt is None or fmt.strip() == FORMAT_VERSION:
        return True  # a missing format is reported by the schema
    reporter.add(doc.loc(doc.root), f"unsupported task format '{short(fmt)}': this Forethought "
                 f"reads format=\"{FORMAT_VERSION}\"; convert the file or use a matching "
                 "version of Forethought")
    return False


# --------------------------------------------------------------------------- entry points


def parse_task(data: bytes, filename: str, specs: Mapping[str, SkillSpec]) -> Task:
    """Parse, validate and build; raise :class:`TaskFormatError` listing every problem."""
    doc = parse_safe(data, filename)
    root = doc.root
    reporter = Reporter()
    if root.tag != "task":
        hint = (" This file is a composite for <include href=...>, not a task."
                if root.tag == "composite" else "")
        raise _single(filename, *_pos(doc, root), f"the root element must be <task format=\"1\" "
                      f"name=...>, found <{short(str(root.tag))}>.{hint}")
    if not _check_version(doc, reporter):
        raise TaskFormatError("", [r.diagnostic() for r in reporter.reports])
    me = Path(filename).resolve()
    load = _Load(specs, reporter, me.parent)
    schema.validate(doc, reporter)
    schema.check_structure(doc, reporter)
    scene_reader = SceneReader(doc, reporter)
    hands = scene_reader.hands(root)
    scene, declared = scene_reader.scene(root)
    names = Names(declared.objects, declared.markers, hands)
    builder = _Builder(doc, load, names, (me,))
    conditions = ConditionParser(doc, names, reporter)
    task_states: tuple[State, ...] = ()
    initial: str | None = None
    states_loc = doc.loc(root)
    success = failure = None
    description = ""
    for el in child_elements(root):
        if el.tag == "states":
            task_states = builder.machine(el)
            initial = el.get("initial")
            states_loc = doc.loc(el)
        elif el.tag == "success":
            success = conditions.holder(el)
        elif el.tag == "failure":
            failure = conditions.holder(el)
        elif el.tag == "description":
            description = inspect.cleandoc(el.text or "")
    check_task_machines(Machine("<states>", "", states_loc, initial, task_states), specs,
                        reporter)
    diags = reporter.diagnostics(filename)
    if diags:
        raise TaskFormatError("", diags)
    return Task(name=root.get("name", ""), file=filename, loc=doc.loc(root), scene=scene,
                hands=hands, initial=initial or "", states=task_states, success=success,
                failure=failure, description=description, any_hands=scene_reader.any_hands)


def _pos(doc: SafeDocument, element: Any) -> tuple[int, int]:
    loc = doc.loc(element)
    return loc.line, loc.col
