"""A rack: several boards of the firmware model in one command, a process per board.

``python -m firmware_model --port A --flash FA --port B --flash FB`` serves each port
from its own flash file in a process of its own (forked after the imports), and its
first process passes the signals it gets on to the others.  The evaluation's robots
are started this way (host.lab.starts), so each board must be the robot started alone
on its file, and one reset or one stop must reach every board.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from host.runtime import flasher
from host.runtime.firmware_process import FirmwareProcess, FirmwareRack, InProcessFirmware
from host.runtime.session import read_kb
from host.runtime.transports.pty import PtyPort
from protocol import FirmwareConfig, KbSave, KbTable, KbWrite, Ping, Pong, StatusReq, Telemetry
from protocol.words import make_word, sensor_vector


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as f:
        return [int(p) for p in f.read().split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is gone as a board; only its parent has not reaped it yet.
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()[0] != "Z"


def _trained(path: Path, seed: int) -> int:
    """A flash file with its own config and one saved example; its config_crc."""
    fw = InProcessFirmware(path)
    try:
        hello = flasher.upload(fw.link, FirmwareConfig(seed=seed, target="P2"))
        word = make_word(sensor_vector((False, True, False, False)), 1 + seed % 4)
        fw.link.command(KbWrite(KbTable.POS_EXAMPLES, (word,)))
        fw.link.command(KbSave())
    finally:
        fw.__exit__()
    return hello.config_crc


def test_each_board_of_a_rack_is_the_robot_started_alone_on_its_file(tmp_path: Path) -> None:
    flashes = [tmp_path / f"board-{i}.flash" for i in range(3)]
    crcs = [_trained(path, seed) for path, seed in zip(flashes, (5, 6, 7))]
    alone = []
    for i, path in enumerate(flashes):
        copy = tmp_path / f"alone-{i}.flash"
        copy.write_bytes(path.read_bytes())
        with FirmwareProcess(copy) as link:
            alone.append((read_kb(link), link.ask(StatusReq(), Telemetry)))
    with FirmwareRack(flashes) as rack:
        rack.spawn()
        links = rack.boot()
        assert [h.config_crc for h in rack.hellos] == crcs, "each board boots its own file"
        assert [(read_kb(link), link.ask(StatusReq(), Telemetry)) for link in links] == alone
        boards = _children(rack.proc.pid)  # type: ignore[union-attr]
        assert len(boards) == 2, "the first board is served by the rack's process, the others by its forks"


def test_one_reset_pin_resets_every_board_from_its_flash_as_it_is_now(tmp_path: Path) -> None:
    flashes = [tmp_path / f"board-{i}.flash" for i in range(2)]
    trained = [tmp_path / f"trained-{i}.flash" for i in range(2)]
    crcs = [_trained(path, seed) for path, seed in zip(trained, (11, 12))]
    with FirmwareRack(flashes) as rack:
        rack.spawn()
        first = rack.boot()
        assert all(h.config_crc not in crcs for h in rack.hellos), "fresh files boot the factory config"
        for link in first:
            link.ask(Ping(1), Pong)
        for src, dst in zip(trained, flashes):
            dst.write_bytes(src.read_bytes())
        links = rack.reset()
        assert [h.config_crc for h in rack.hellos] == crcs
        for link in links:
            assert (link.stats.frames_rx, link.stats.frames_tx) == (1, 0), "the new link has seen the HELLO alone"
            assert link.ask(Ping(2), Pong) == Pong(2)
            assert link.ask(StatusReq(), Telemetry).nacks == 0


def test_a_stopped_rack_leaves_no_board_running(tmp_path: Path) -> None:
    rack = FirmwareRack([tmp_path / "a.flash", tmp_path / "b.flash", tmp_path / "c.flash"])
    rack.spawn()
    rack.boot()
    assert rack.proc is not None
    boards = _children(rack.proc.pid)
    assert len(boards) == 2 and all(_alive(pid) for pid in boards)
    assert rack.stop() == 0, "every board stopped by the SIGTERM passed on to it"
    deadline = time.monotonic() + 5
    while any(_alive(pid) for pid in boards) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in boards)
    assert all((tmp_path / name).stat().st_size > 0 for name in ("a.flash", "b.flash", "c.flash"))


@pytest.mark.parametrize("bad", [0, 1], ids=["first board", "a forked board"])
def test_a_board_that_cannot_boot_stops_the_rack_with_its_error(tmp_path: Path, bad: int) -> None:
    from host.errors import FirmwareProcessError

    flashes = [tmp_path / "a.flash", tmp_path / "b.flash"]
    flashes[bad].mkdir()  # a directory is no flash file
    rack = FirmwareRack(flashes)
    rack.spawn()
    started = time.monotonic()
    with pytest.raises(FirmwareProcessError, match=f"exited at boot: .*{flashes[bad].name}"):
        rack.boot()
    assert time.monotonic() - started < 10, "not the boot timeout: the rack stopped at once"
    assert rack.proc is None and rack.ptys == []


def test_a_reset_before_the_rack_booted_is_refused(tmp_path: Path) -> None:
    from host.errors import FirmwareProcessError

    rack = FirmwareRack([tmp_path / "a.flash"])
    with pytest.raises(FirmwareProcessError, match="before every board of the rack had booted"):
        rack.reset()


@pytest.mark.parametrize("args, says", [
    (["--port", "{0}", "--port", "{1}", "--flash", "{2}/a.flash"], "needs one --flash per --port, got 1"),
    (["--port", "{0}", "--flash", "{2}/a.flash", "--port", "{1}", "--flash", "{2}/a.flash"], "a flash file of its own"),
    (["--port", "{0}", "--flash", "{2}/a.flash", "--port", "/nonexistent/tty", "--flash", "{2}/b.flash"],
     "cannot open port /nonexistent/tty"),
    (["--memory-map", "--flash", "{2}/a.flash", "--flash", "{2}/b.flash"], "give --flash once"),
])
def test_a_rack_given_wrong_pairs_says_so_and_touches_no_file(tmp_path: Path, args: list[str], says: str) -> None:
    with PtyPort() as p0, PtyPort() as p1:
        argv = [a.format(p0.device, p1.device, tmp_path) for a in args]
        proc = subprocess.run([sys.executable, "-m", "firmware_model", *argv],
                              capture_output=True, text=True, timeout=20)
    assert proc.returncode == 2 and says in proc.stderr, proc.stderr
    assert list(tmp_path.iterdir()) == [], "no flash file is made before the pairs are checked"
