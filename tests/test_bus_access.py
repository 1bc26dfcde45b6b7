"""Access control that zenoh provides: bus config files, authentication, ACL, TLS (issue 9).

Everything runs over loopback on ephemeral ports, with the example files of
docs/examples/bus/ copied to ``tmp_path`` (so the tests also prove that the
documented examples work). The robot node serves a MockRobot, whose state tells
whether a refused command moved it. TLS certificates are made with the
``openssl`` command line for the test, if it is installed (else those tests skip).
"""

from __future__ import annotations

import logging
import re
import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from bus_support import make_mock, run_bounded, start_call

from forethought.architecture.bus import Bus, RemoteRobot, RobotNode
from forethought.architecture.bus.config import BusConfig, check_listen, make_config
from forethought.architecture.bus.configfile import load_bus_config, parse_bus_config
from forethought.architecture.cli import main
from forethought.architecture.interfaces.errors import BusError, InputError

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples" / "bus"
NAME = "acl"
LINK = 1.0  # s, given to a connecting session to link (or to fail its handshake)
CLOSE_BOUND = 5.0  # s, hang guard for Bus.close


@pytest.fixture
def examples(tmp_path: Path) -> Path:
    """The documented example files, copied where the test may add certificates."""
    return Path(shutil.copytree(EXAMPLES, tmp_path / "bus"))


def _close(*buses: Bus) -> None:
    for bus in buses:
        assert run_bounded(bus.close, CLOSE_BOUND)[0], "Bus.close hung"


#: The session of the running robot_node, by robot name: what the node itself sees.
NODE_BUS: dict[str, Bus] = {}


@contextmanager
def robot_node(listen: str, config: Path) -> Iterator[tuple[str, object]]:
    """A RobotNode around a MockRobot behind ``config``; yields (endpoint, the mock)."""
    robot = make_mock()
    bus = Bus(listen=[listen], config=config)
    NODE_BUS[NAME] = bus
    try:
        with RobotNode(bus, robot, name=NAME):
            (endpoint,) = bus.locators()
            yield endpoint, robot
    finally:
        _close(bus)


@contextmanager
def peers(endpoint: str, *configs: Path | None) -> Iterator[list[Bus]]:
    """One session connected to ``endpoint`` per config, given :data:`LINK` s to link."""
    buses: list[Bus] = []
    try:
        for config in configs:
            buses.append(Bus(connect=[endpoint], config=config))
        deadline = time.monotonic() + LINK
        while not all(b.peers() for b in buses) and time.monotonic() < deadline:
            time.sleep(0.02)
        yield buses
    finally:
        _close(*buses)


def _key(leaf: str) -> str:
    return f"forethought/robot/{NAME}/{leaf}"


def assert_cannot_reach(bus: Bus) -> None:
    """No link, no robot in sight, and every query of the robot's keys unanswered."""
    assert bus.peers() == []
    assert bus.alive_tokens("forethought/robot/*/alive", timeout=0.2) == []
    for leaf in ("info", "state", "step", "shutdown"):
        t0 = time.monotonic()
        with pytest.raises(BusError, match="no reply"):
            bus.query(_key(leaf), {"command": None, "n": 1} if leaf == "step" else None,
                      timeout=0.5)
        assert time.monotonic() - t0 < 0.6


def assert_reads_but_cannot_command(watcher: Bus, driver: Bus, robot: object) -> RemoteRobot:
    """The watcher reads info, state and the telemetry of the driver's steps, nothing more.

    Returns the driver's RemoteRobot. The watcher uses plain queries, as any
    zenoh client would (a RemoteRobot would also try to become the driver).
    """
    assert watcher.alive_tokens("forethought/robot/*/alive") == [_key("alive")]
    assert watcher.query(_key("info"), timeout=1.0)["control_dt"] > 0
    telemetry = watcher.subscribe(_key("telemetry"))
    time.sleep(0.2)  # the subscription reaches the node
    clock = robot.read_state().time  # type: ignore[attr-defined]
    for leaf, request in (("step", {"command": None, "n": 5}), ("shutdown", None)):
        with pytest.raises(BusError, match="no reply"):
            watcher.query(_key(leaf), request, timeout=0.5)
        with pytest.raises(BusError, match="no reply"):  # nor through a wildcard
            watcher.query(f"forethought/robot/*/{leaf}", request, timeout=0.5)
    assert robot.read_state().time == clock, "a refused step moved the robot"  # type: ignore[attr-defined]
    assert watcher.query(_key("state"), timeout=1.0)["time"] == clock
    # The driver still commands it, and the watcher sees that on telemetry.
    driving = RemoteRobot(driver, NAME, wait=2.0)
    stepped = driving.step(None, n=3)
    assert stepped.time > clock
    got = telemetry.get(timeout=2.0)
    assert got is not None and got[1]["time"] == pytest.approx(stepped.time)
    assert watcher.query(_key("state"), timeout=1.0)["time"] == pytest.approx(stepped.time)
    # Nor can it pose as a driver: the node watches the driver's liveliness token to hold
    # the robot when the driver dies, and a token declared by the watcher never reaches it.
    fake = watcher.declare_token(_key("driver/posing-as-a-driver"))
    try:
        time.sleep(0.3)
        seen = NODE_BUS[NAME].alive_tokens(_key("driver/*"), timeout=1.0)
        assert seen == [_key(f"driver/{driving.driver}")], seen
    finally:
        watcher.release(fake)
    return driving


# --------------------------------------------------------------------------- user/password + ACL


def test_users_and_acl_of_the_example_keep_strangers_out_and_watchers_read_only(
        examples: Path, tmp_path: Path) -> None:
    (tmp_path / "wrong.json5").write_text(
        '{transport: {auth: {usrpwd: {user: "watcher", password: "guess"}}}}')
    (tmp_path / "nobody.json5").write_text(
        '{transport: {auth: {usrpwd: {user: "nobody", password: "x"}}}}')
    with robot_node("tcp/127.0.0.1:0", examples / "robot.json5") as (endpoint, robot), \
            peers(endpoint, None, tmp_path / "wrong.json5", tmp_path / "nobody.json5",
                  examples / "watcher.json5", examples / "driver.json5") as buses:
        *strangers, watcher, driver = buses
        for bus in strangers:  # no credentials, a wrong password, an unknown user
            assert_cannot_reach(bus)
        driving = assert_reads_but_cannot_command(watcher, driver, robot)
        # A shutdown from the driver is honoured: its rights include every key.
        driving.shutdown_node()
        assert watcher.alive_tokens("forethought/robot/*/alive", timeout=1.0) == []


@pytest.mark.slow
def test_run_listen_feed_applies_the_bus_config(examples: Path) -> None:
    """``run --listen EP --bus-config robot.json5``: the watch feed authenticates too.

    Slow (about 6 s) only for loading the task and building its PyBullet world.
    """
    from forethought.architecture.runner import load_all, local_robot

    loaded = load_all("pick_and_place", "panda")
    config = load_bus_config(examples / "robot.json5")
    with local_robot(loaded, 0, ["tcp/127.0.0.1:0"], bus_config=config) as (feed, robot, _):
        assert feed.config is config
        (endpoint,) = feed.locators()
        with peers(endpoint, None, examples / "watcher.json5") as (stranger, watcher):
            assert stranger.peers() == []
            assert watcher.peers() != []
            telemetry = watcher.subscribe("forethought/robot/*/telemetry")
            time.sleep(0.2)
            robot.step(None, n=1)
            got = telemetry.get(timeout=2.0)
            assert got is not None and got[0] == "forethought/robot/robot/telemetry"


# --------------------------------------------------------------------------- mutual TLS + ACL


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=30)


def make_certs(folder: Path) -> None:
    """A throwaway CA and certificates for robot (server, SAN 127.0.0.1), driver and watcher."""
    folder.mkdir(parents=True, exist_ok=True)
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    _openssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "1",
             "-subj", "/CN=forethought-test-ca", cwd=folder)
    for name in ("robot", "driver", "watcher"):
        _openssl("req", *ec, "-keyout", f"{name}.key", "-out", f"{name}.csr",
                 "-subj", f"/CN={name}", cwd=folder)
        (folder / f"{name}.ext").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
        _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
                 "-CAcreateserial", "-out", f"{name}.pem", "-days", "1",
                 "-extfile", f"{name}.ext", cwd=folder)


@pytest.fixture
def tls_examples(examples: Path) -> Path:
    if shutil.which("openssl") is None:
        pytest.skip("the openssl command is not installed: cannot make test certificates")
    make_certs(examples / "certs")
    return examples


def test_mutual_tls_example_identifies_peers_by_certificate(
        tls_examples: Path, tmp_path: Path) -> None:
    ex = tls_examples
    # A peer that trusts the CA but shows no certificate of its own gets no link.
    (tmp_path / "anonymous.json5").write_text(
        f'{{transport: {{link: {{tls: {{root_ca_certificate: "{ex / "certs" / "ca.pem"}"}}}}}}}}')
    with robot_node("tls/127.0.0.1:0", ex / "robot-tls.json5") as (endpoint, robot):
        assert endpoint.startswith("tls/127.0.0.1:")
        with peers(endpoint, None, tmp_path / "anonymous.json5", ex / "watcher-tls.json5",
                   ex / "driver-tls.json5") as (plain, anonymous, watcher, driver):
            assert_cannot_reach(plain)
            assert_cannot_reach(anonymous)
            assert_reads_but_cannot_command(watcher, driver, robot)


# ------------------------------------------------------------------- the examples themselves


DOC = EXAMPLES.parents[1] / "bus-access.md"


def test_doc_links_every_example_file_and_only_existing_ones() -> None:
    linked = set(re.findall(r"\(examples/bus/([^)]+)\)", DOC.read_text()))
    shipped = {p.name for p in EXAMPLES.iterdir()}
    assert linked == shipped


def test_watcher_script_of_the_doc_reads_telemetry(examples: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 1, "docs/bus-access.md should have one python block (the watcher)"
    robot = make_mock()
    node_bus = Bus(listen=["tcp/127.0.0.1:0"], config=examples / "robot.json5")
    try:
        with RobotNode(node_bus, robot, name="robot"):
            (endpoint,) = node_bus.locators()
            script = blocks[0]
            for name, value in (("ENDPOINT", endpoint), ("CONFIG", str(examples / "watcher.json5")),
                                ("SAMPLES", 3)):
                script, n = re.subn(rf"^{name} = .*$", f"{name} = {value!r}", script, flags=re.M)
                assert n == 1, name
            with peers(endpoint, examples / "driver.json5") as (driver,):
                driving = RemoteRobot(driver, "robot", wait=2.0)
                watcher, out = start_call(lambda: exec(script, {"__name__": "doc"}))
                while watcher.is_alive() and robot.read_state().time < 10.0:
                    driving.step(None, n=10)
                    time.sleep(0.05)
                watcher.join(CLOSE_BOUND)
            assert not watcher.is_alive() and "error" not in out, out
    finally:
        _close(node_bus)
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("watching ")
    assert len([line for line in printed if line.startswith("t=")]) == 3, printed


@pytest.mark.parametrize("name", ["robot.json5", "driver.json5", "watcher.json5"])
def test_examples_are_accepted_by_bus(examples: Path, name: str) -> None:
    config = load_bus_config(examples / name)
    assert config.source.endswith(name)
    assert config.summary == {
        "robot.json5": "user/password authentication of peers, access control",
        "driver.json5": "as user 'driver'", "watcher.json5": "as user 'watcher'"}[name]
    listen = ["tcp/127.0.0.1:0"] if name == "robot.json5" else []
    bus = Bus(listen=listen, config=config)
    try:
        assert bus.config is config
    finally:
        _close(bus)


def test_robot_example_authenticates_so_it_may_listen_on_the_lan(examples: Path) -> None:
    # Checked without binding: check_listen is what Bus and the CLI apply before opening.
    config = load_bus_config(examples / "robot.json5")
    assert config.authenticates == ("*",)
    check_listen(["tcp/0.0.0.0:7447", "tcp/192.168.1.20:7447"], config)
    with pytest.raises(InputError, match=r"refusing 'tcp/0\.0\.0\.0:7447'"):
        check_listen(["tcp/0.0.0.0:7447"], load_bus_config(examples / "driver.json5"))


def test_tls_examples_are_accepted_with_certificates(tls_examples: Path) -> None:
    robot = load_bus_config(tls_examples / "robot-tls.json5")
    assert robot.authenticates == ("tls", "quic")
    assert robot.summary == "mutual TLS, access control"
    check_listen(["tls/0.0.0.0:7447"], robot)
    with pytest.raises(InputError, match=r"refusing 'tcp/0\.0\.0\.0:7447'"):
        check_listen(["tcp/0.0.0.0:7447"], robot)  # mTLS authenticates TLS links only
    for name in ("driver-tls.json5", "watcher-tls.json5"):
        assert load_bus_config(tls_examples / name).authenticates == ()


def test_tls_example_without_its_certificates_names_each_missing_file(examples: Path) -> None:
    with pytest.raises(InputError) as err:
        load_bus_config(examples / "robot-tls.json5")
    rows = [str(d) for d in err.value.diagnostics]
    assert len(rows) == 3, rows
    for row, key in zip(rows, ("root_ca_certificate", "listen_certificate",
                               "listen_private_key"), strict=True):
        assert row.startswith(f"{examples / 'robot-tls.json5'}:")
        assert f"transport.link.tls.{key}: no such file" in row


# --------------------------------------------------------------------------- the JSON5 reader


def test_json5_reader_reads_what_zenoh_config_files_use() -> None:
    import math

    from forethought.architecture.bus import json5

    doc = json5.loads("""// a comment
{
  mode: 'peer', /* a block
  comment */ "quoted": "a\\"b\\u0041\\x42\\
c",
  $odd_name1: [1, -2, +3, .5, 5., 1e3, 0x1F, -Infinity, NaN, true, false, null,],
  nested: {list: [{}, []],},
}""", "F")
    value = doc.value
    assert value["mode"] == "peer"
    assert value["quoted"] == 'a"bABc'
    numbers = value["$odd_name1"]
    assert numbers[:7] == [1, -2, 3, 0.5, 5.0, 1000.0, 31]
    assert numbers[7] == -math.inf and math.isnan(numbers[8])
    assert numbers[9:] == [True, False, None]
    assert value["nested"] == {"list": [{}, []]}
    assert doc.where[("mode",)] == (3, 3)
    assert doc.where[("nested", "list")] == (7, 12)
    assert doc.where[("$odd_name1", 6)] == (6, 40)


@pytest.mark.parametrize(("text", "expected"), [
    ("{a: 01}", "F:1:5: '01' is not a number"),
    ("{a: [1 2]}", "F:1:8: expected ',' or ']' after an array item, found '2'"),
    ("{a: 'open}", "F:1:5: string is never closed"),
    ("{a: 1} {}", "F:1:8: expected the end of the document"),
    ("/* never closed", "F:1:1: comment '/*' is never closed"),
    ("{a: '\\1'}", "F:1:6: '\\1' is not a valid escape"),
    ("{a: " + "9" * 70 + "}", "F:1:5: number literal longer than 64 characters"),
    ("[" * 80, "F:1:66: nested deeper than 64 levels"),
])
def test_json5_syntax_errors_are_located(text: str, expected: str) -> None:
    from forethought.architecture.bus import json5

    with pytest.raises(InputError) as err:
        json5.loads(text, "F")
    assert str(err.value).startswith(expected), str(err.value)


# --------------------------------------------------------------------------- merging and checks


def _get(config: object, key: str) -> object:
    import json

    return json.loads(config.get_json(key))  # type: ignore[attr-defined]


def test_file_settings_merge_over_the_safe_defaults() -> None:
    config = parse_bus_config("{connect: {retry: {period_max_ms: 5000}}, "
                              "transport: {link: {tx: {lease: 3000}}}}")
    c = make_config(["tcp/127.0.0.1:0"], extra=config)
    retry = _get(c, "connect/retry")
    assert isinstance(retry, dict)
    assert retry["period_max_ms"] == 5000
    assert retry["period_init_ms"] == 200  # ours: the file did not say
    assert _get(c, "transport/link/tx/lease") == 3000
    assert _get(c, "transport/unicast/open_timeout") == 1000
    assert _get(c, "mode") == "peer"
    assert _get(c, "scouting/multicast/enabled") is False
    assert _get(c, "listen/endpoints") == ["tcp/127.0.0.1:0"]


def test_multicast_comes_back_only_when_the_file_says_so(caplog: pytest.LogCaptureFixture
                                                         ) -> None:
    quiet = make_config(extra=parse_bus_config("{scouting: {gossip: {enabled: true}}}"))
    assert _get(quiet, "scouting/multicast/enabled") is False
    with caplog.at_level(logging.WARNING, logger="forethought.bus"):
        loud = make_config(extra=parse_bus_config("{scouting: {multicast: {enabled: true}}}",
                                                  "m.json5"))
    assert _get(loud, "scouting/multicast/enabled") is True
    assert "m.json5: multicast scouting is on" in caplog.text


@pytest.mark.parametrize(("text", "expected"), [
    ("{\n  mode: 'peer',\n  transport: {auth: {usrpwd: {user: 'a', password: 'b'}}},\n  x: ,\n}",
     "F:4:6: expected a value"),
    ("{a: 1,\n a: 2}", "F:2:2: key 'a' given twice (first at line 1, column 2)"),
    ('{"listen": {"endpoints": ["tcp/0.0.0.0:1"]}}', "F:1:13: listen.endpoints: endpoints "
     "come from --listen"),
    ("{mode: 'router'}", "F:1:2: mode: Forethought sessions are zenoh peers"),
    ("{adminspace: {permissions: {write: true}}}", "F:1:2: adminspace: Forethought keeps"),
    ("{\n  acces_control: {enabled: true}}", "F:2:3: acces_control: zenoh refused it: unknown "
     "setting (did you mean 'access_control'?)"),
    ("{transport: {link: {tls: {enable_mtls: 'yes'}}}}", "F:1:27: transport.link.tls."
     "enable_mtls: zenoh refused it: invalid type: string \"yes\", expected a boolean"),
    ("{transport: {auth: {usrpwd: {dictionary_file: 'no-such-users.txt'}}}}",
     "F:1:30: transport.auth.usrpwd.dictionary_file: no such file"),
    ("{access_control: {enabled: true, subjects: [{id: 's', usernames: ['u']}],\n"
     " rules: [{id: 'r', permission: 'allow', flows: ['ingress'], messages: ['query'],\n"
     "          key_exprs: ['a/**']}],\n"
     " policies: [{rules: ['nope'], subjects: ['s']}]}}",
     "F:1:2: access_control: zenoh refused it: Access control not enabled due to: Rule "
     "'nope' in policy #0 does not exist in rules list"),
    ("[1, 2]", "F:1:1: expected an object of zenoh settings"),
])
def test_bad_config_is_located(text: str, expected: str, tmp_path: Path) -> None:
    with pytest.raises(InputError) as err:
        parse_bus_config(text, "F", base_dir=tmp_path)
    assert str(err.value).startswith(expected), str(err.value)


def test_every_problem_is_listed_once_at_its_key(tmp_path: Path) -> None:
    with pytest.raises(InputError) as err:
        parse_bus_config("{transport: {link: {tls: {foo: 1, enable_mtls: 'x'}}, authx: 1}}", "F")
    rows = [str(d) for d in err.value.diagnostics]
    assert [r.split(": zenoh refused it: ")[0] for r in rows] == [
        "F:1:27: transport.link.tls.foo", "F:1:35: transport.link.tls.enable_mtls",
        "F:1:55: transport.authx"]
    assert "zenoh refused it: unknown setting (did you mean 'auth'?); known: " in rows[2]


def test_users_file_format_is_checked_before_any_session_listens(tmp_path: Path) -> None:
    (tmp_path / "users.txt").write_text("driver:secret\nwatcher-without-password\n")
    (tmp_path / "c.json5").write_text("{transport: {auth: {usrpwd: {dictionary_file: "
                                      "'users.txt'}}}}")
    with pytest.raises(InputError, match=r"c\.json5:1:21: transport\.auth\.usrpwd: zenoh "
                                         r"refused it: .*invalid format"):
        load_bus_config(tmp_path / "c.json5")


def test_an_empty_users_file_is_refused(tmp_path: Path) -> None:
    # zenoh reads an empty users file as "no authentication": every peer would get in.
    (tmp_path / "users.txt").write_text("\n   \n")
    with pytest.raises(InputError, match=r"F:1:30: transport\.auth\.usrpwd\.dictionary_file: "
                                         r".*users\.txt' has no 'user:password' line"):
        parse_bus_config("{transport: {auth: {usrpwd: {dictionary_file: 'users.txt'}}}}", "F",
                         base_dir=tmp_path)


def test_unreadable_and_oversized_files_are_input_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"nope\.json5: cannot read the bus config"):
        load_bus_config(tmp_path / "nope.json5")
    big = tmp_path / "big.json5"
    big.write_text("{id: '" + "a" * (1 << 20) + "'}")
    with pytest.raises(InputError, match="larger than 1048576 bytes"):
        load_bus_config(big)


# ------------------------------------------------------------------- listening beyond loopback


@pytest.mark.parametrize("endpoint", ["tcp/0.0.0.0:7447", "tcp/[::]:7447",
                                      "tcp/192.168.1.20:7447", "tcp/robot.example:7447",
                                      "tls/0.0.0.0:7447"])
def test_listening_beyond_loopback_needs_authentication(endpoint: str,
                                                        caplog: pytest.LogCaptureFixture
                                                        ) -> None:
    with pytest.raises(InputError, match=r"anyone who can reach the port could watch the "
                                         r"robot and.*command it"):
        Bus(listen=[endpoint])  # refused before any socket is bound
    with caplog.at_level(logging.WARNING, logger="forethought.bus"):
        check_listen([endpoint], BusConfig(insecure_listen=True))
    assert "without authentication (insecure listen allowed)" in caplog.text


@pytest.mark.parametrize("endpoint", ["tcp/127.0.0.1:0", "tcp/127.0.0.2:7447",
                                      "tcp/localhost:7447", "tcp/[::1]:7447",
                                      "tcp/[::ffff:127.0.0.1]:7447",
                                      "unixsock-stream//tmp/forethought.sock"])
def test_loopback_needs_no_authentication(endpoint: str) -> None:
    check_listen([endpoint])


@pytest.mark.parametrize("command", [
    ["run", "pick_and_place", "--embodiment", "panda"],
    ["sim", "--task", "pick_and_place", "--embodiment", "panda"],
])
def test_cli_refuses_an_unauthenticated_lan_listen(command: list[str],
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*command, "--listen", "tcp/0.0.0.0:0"]) == 2
    err = capsys.readouterr().err
    assert "--listen: refusing 'tcp/0.0.0.0:0'" in err
    assert "anyone who can reach the port could watch the robot" in err
    assert "--insecure-listen" in err


@pytest.mark.parametrize("command", [
    ["run", "pick_and_place", "--embodiment", "panda"],
    ["sim", "--task", "pick_and_place", "--embodiment", "panda", "--listen", "tcp/127.0.0.1:0"],
])
def test_cli_bad_bus_config_is_a_located_exit_2(command: list[str], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.json5"
    bad.write_text("{\n  transport: {\n    auth: {usrpwd: {user: 'driver' password: 'x'}},\n"
                   "  },\n}\n")
    assert main([*command, "--bus-config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3:36: expected ',' or '}}' after the value of 'user'" in err


# ------------------------------------------------------------------- one episode, end to end


@pytest.mark.slow
def test_episode_through_the_acl_equals_the_golden_one(examples: Path, tmp_path: Path) -> None:
    """``sim --bus-config robot.json5`` driven by ``run --bus-config driver.json5`` (about 15 s).

    While the episode runs, a peer without credentials reaches nothing and the
    watcher receives telemetry but its steps and shutdowns get no reply; the
    episode succeeds with the very trace of the golden in-process run.
    """
    import json
    import os
    import sys

    from test_golden_traces import GOLDEN, _comparable

    from forethought.architecture.trace import read_trace

    proc = subprocess.Popen(
        [sys.executable, "-m", "forethought", "sim", "--task", "pick_and_place",
         "--embodiment", "panda", "--listen", "tcp/127.0.0.1:0",
         "--bus-config", str(examples / "robot.json5")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.stdout is not None
    try:
        endpoint = None
        for line in proc.stdout:
            found = re.search(r"listening on (tcp/127\.0\.0\.1:\d+)", line)
            if found:
                endpoint = found.group(1)
                break
        assert endpoint is not None, "the sim process did not report its endpoint"
        trace = tmp_path / "t.jsonl"
        with peers(endpoint, None, examples / "watcher.json5") as (stranger, watcher):
            telemetry = watcher.subscribe("forethought/robot/robot/telemetry")
            time.sleep(0.2)  # the subscription reaches the node before the episode starts
            run, out = start_call(lambda: main([
                "run", "pick_and_place", "--embodiment", "panda", "--connect", endpoint,
                "--bus-config", str(examples / "driver.json5"), "--trace", str(trace),
                "--quiet"]))
            first = telemetry.get(timeout=60.0)
            assert first is not None, "no telemetry reached the watcher"
            assert_cannot_reach(stranger)
            for leaf, request in (("step", {"command": None, "n": 100}), ("shutdown", None)):
                with pytest.raises(BusError, match="no reply"):
                    watcher.query(f"forethought/robot/robot/{leaf}", request, timeout=0.5)
            run.join(120.0)
            assert not run.is_alive(), "the episode did not end"
            samples = 1
            while telemetry.get(timeout=0.2) is not None:
                samples += 1
        assert out.get("result") == 0, out
    finally:
        if proc.poll() is None:
            proc.terminate()
        proc.wait(timeout=10)
        proc.stdout.close()
    assert samples > 100
    golden = GOLDEN / "pick_and_place-panda-nominal-seed0.jsonl"
    want = [json.loads(line) for line in golden.read_text().splitlines()]
    got = [json.loads(json.dumps(e)) for e in _comparable(read_trace(trace).events)]
    assert got == want
