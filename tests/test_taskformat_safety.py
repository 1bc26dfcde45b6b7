"""Task files are untrusted: no DTD, no entity, no network, bounded size and depth.

The secret-file tests put a recognisable string in a temporary file and check
that it never reaches an error message, a diagnostic or a Task.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest_taskformat import skill_specs
from lxml import etree

from forethought.architecture.interfaces.errors import TaskFormatError
from forethought.architecture.taskformat import (
    MAX_BYTES,
    MAX_DEPTH,
    load_task,
    parse_task_bytes,
    safe_xml,
)
from forethought.statemachines import task_path

SPECS = skill_specs()
SECRET = "S3CRET-7f1c9e-do-not-leak"
PICK = task_path("pick_and_place").read_bytes()


@pytest.fixture
def secret_file(tmp_path: Path) -> Path:
    p = tmp_path / "secret.txt"
    p.write_text(SECRET, encoding="utf-8")
    return p


def rejected(data: bytes, filename: str = "evil.xml") -> TaskFormatError:
    with pytest.raises(TaskFormatError) as info:
        parse_task_bytes(data, filename, SPECS)
    return info.value


def everything_said(err: TaskFormatError) -> str:
    return str(err) + "\n".join(repr(d) for d in err.diagnostics)


@pytest.fixture
def parser_must_not_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if lxml is asked to parse anything."""

    def boom(*args: object, **kwargs: object) -> None:
        raise AssertionError("the XML parser was called on a document that should be refused")

    monkeypatch.setattr(safe_xml.etree, "fromstring", boom)


def test_external_entity_is_refused_and_the_secret_never_appears(secret_file: Path,
                                                                 parser_must_not_run: None):
    doc = PICK.replace(
        b'<task format="1"',
        f'<!DOCTYPE task [<!ENTITY xxe SYSTEM "{secret_file.as_uri()}">]>\n<task format="1"'
        .encode(),
    ).replace(b"<description>", b"<description>&xxe;")
    err = rejected(doc)
    [d] = err.diagnostics
    assert "DOCTYPE is not allowed" in d.message
    line = doc[: doc.index(b"<!DOCTYPE")].count(b"\n") + 1
    assert (d.line, d.col) == (line, 1)
    assert SECRET not in everything_said(err)


def test_parameter_entity_and_external_dtd_are_refused(secret_file: Path,
                                                       parser_must_not_run: None):
    for decl in (f'<!DOCTYPE task [<!ENTITY % p SYSTEM "{secret_file.as_uri()}"> %p;]>',
                 f'<!DOCTYPE task SYSTEM "{secret_file.as_uri()}">',
                 '<!doctype task SYSTEM "http://127.0.0.1:9/evil.dtd">'):
        err = rejected(f'<?xml version="1.0"?>\n{decl}\n<task format="1" name="x"/>'.encode())
        assert "is not allowed" in str(err) and err.diagnostics[0].line == 2
        assert SECRET not in everything_said(err)


def test_billion_laughs_is_refused_before_parsing(parser_must_not_run: None):
    lol = ['<!ENTITY lol0 "lol">'] + [
        f'<!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10}">' for i in range(1, 10)
    ]
    doc = ('<?xml version="1.0"?>\n<!DOCTYPE task [\n' + "\n".join(lol)
           + ']>\n<task format="1" name="lol">&lol9;</task>').encode()
    err = rejected(doc)
    assert "DOCTYPE is not allowed" in str(err)
    assert "lol" not in err.diagnostics[0].message


def test_entity_declared_inside_a_comment_is_still_refused(parser_must_not_run: None):
    # Conservative on purpose: a DOCTYPE anywhere, even in a comment, is refused.
    err = rejected(b'<!-- <!ENTITY x "y"> -->\n<task format="1" name="x"/>')
    assert "<!ENTITY is not allowed" in str(err)


def test_undeclared_entity_reference_is_an_error_not_an_expansion(secret_file: Path):
    doc = PICK.replace(b"<description>", b"<description>&xxe;")
    err = rejected(doc)
    assert "Entity 'xxe' not defined" in str(err)


def test_the_parser_itself_expands_nothing(secret_file: Path):
    # Second line of defence: even if a DTD got past the text check, the parser
    # configuration neither loads external entities nor substitutes internal ones.
    doc = (f'<!DOCTYPE a [<!ENTITY ext SYSTEM "{secret_file.as_uri()}">'
           f'<!ENTITY inner "{SECRET}">]><a>&ext;|&inner;</a>').encode()
    root = etree.fromstring(doc, safe_xml.make_parser())
    # The references stay references: no text, tail or serialisation holds the content.
    assert [type(n) for n in root] == [etree._Entity, etree._Entity]
    assert SECRET not in etree.tostring(root, encoding="unicode")
    assert all(SECRET not in (n.text or "") + (n.tail or "") for n in root.iter())


def test_xinclude_is_not_processed(secret_file: Path):
    doc = PICK.replace(
        b"<hands>",
        f'<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="{secret_file.as_uri()}"'
        f' parse="text"/>\n  <hands>'.encode(),
    )
    err = rejected(doc)
    assert SECRET not in everything_said(err)
    assert any("include" in d.message for d in err.diagnostics)


def test_include_may_not_leave_the_task_directory(tmp_path: Path, secret_file: Path):
    inner = tmp_path / "tasks"
    inner.mkdir()
    outside = tmp_path / "outside.xml"
    outside.write_text(f'<composite format="1" id="x" initial="y"><!-- {SECRET} --></composite>')
    for href in ("../outside.xml", str(outside), outside.as_uri(), "../secret.txt"):
        task = inner / "t.xml"
        task.write_bytes(PICK.replace(
            b'<composite id="pick" initial="approach">',
            f'<include href="{href}" id="pick2"/>\n    <composite id="pick" initial="approach">'
            .encode()))
        with pytest.raises(TaskFormatError) as info:
            load_task(task, SPECS)
        said = everything_said(info.value)
        assert SECRET not in said
        assert "href must be a relative path" in said or "outside the task's directory" in said


def test_deep_nesting_is_refused_with_its_position():
    depth = MAX_DEPTH + 1
    doc = ("<task>" + "<all>" * (depth - 1) + "</all>" * (depth - 1) + "</task>").encode()
    err = rejected(doc)
    [d] = err.diagnostics
    assert f"deeper than {MAX_DEPTH} levels" in d.message
    assert (d.line, d.col) == (1, len("<task>") + len("<all>") * (depth - 2) + 1)


def test_nesting_at_the_limit_is_parsed():
    doc = ("<a>" * MAX_DEPTH + "</a>" * MAX_DEPTH).encode()
    parsed = safe_xml.parse_safe(doc, "ok.xml")
    assert len(list(parsed.root.iter())) == MAX_DEPTH


def test_very_deep_nesting_is_refused(parser_must_not_run: None):
    err = rejected(b"<a>" * 100_000)
    assert "deeper than" in str(err)


def test_size_limit(tmp_path: Path, parser_must_not_run: None):
    big = PICK.replace(b"</task>", b"<!--" + b"x" * MAX_BYTES + b"--></task>")
    err = rejected(big)
    assert "limited to" in str(err)
    path = tmp_path / "big.xml"
    path.write_bytes(big)
    with pytest.raises(TaskFormatError, match="limited to"):
        load_task(path, SPECS)


@pytest.mark.parametrize(
    ("data", "phrase", "pos"),
    [
        (b'<task format="1">\n  caf\xe9</task>', "not valid UTF-8", (2, 6)),
        (b"\xff\xfe<\x00t\x00a\x00s\x00k\x00/\x00>\x00", "not valid UTF-8", (1, 1)),
        (b'<task format="1">\x00</task>', "U+0000 is not allowed", (1, 18)),
        (b'<?xml version="1.0" encoding="ISO-8859-1"?><task/>', "encoding 'ISO-8859-1'", (1, 31)),
        (b'<?xml version="1.0" encoding="UTF-16"?><task/>', "encoding 'UTF-16'", (1, 31)),
    ],
)
def test_only_utf8_is_read(data: bytes, phrase: str, pos: tuple[int, int],
                           parser_must_not_run: None):
    [d] = rejected(data).diagnostics
    assert phrase in d.message and (d.line, d.col) == pos


def test_utf8_bom_and_declaration_are_accepted():
    task = parse_task_bytes(b"\xef\xbb\xbf" + PICK, "bom.xml", SPECS)
    assert task.name == "pick_and_place"


def test_huge_values_do_not_flood_messages():
    flood = "x" * 100_000
    doc = PICK.replace(b'value="0.15"', f'value="{flood}"'.encode()).replace(
        b'skill="lift"', f'skill="{flood}"'.encode())
    err = rejected(doc)
    assert all(len(d.message) < 500 for d in err.diagnostics), [len(d.message)
                                                                for d in err.diagnostics]
