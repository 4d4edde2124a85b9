"""The host link over pyserial's loop:// (one end is enough) and an in-memory pair."""

from __future__ import annotations

import pytest

from host.errors import LinkError, NackError
from host.runtime.link import Link
from host.runtime.transports import open_port
from host.runtime.transports.memory import memory_pair
from protocol import Ack, Nack, NackCode, Ping, Pong, SetMode, encode_message


@pytest.fixture
def loop_link() -> Link:
    port = open_port("loop://", timeout=0.01)
    link = Link(port, reply_timeout=0.05, retries=2)
    yield link
    port.close()


def test_loop_returns_what_was_sent_and_counts_it(loop_link: Link) -> None:
    seq = loop_link.send(Ping(0x01020304))
    got = loop_link.wait_for(lambda m: isinstance(m, Ping), 1.0)
    assert got == Ping(0x01020304)
    s = loop_link.stats
    assert (s.frames_tx, s.frames_rx) == (1, 1)
    assert s.bytes_tx == s.bytes_rx == len(encode_message(Ping(0x01020304), seq))
    assert loop_link.seq == (seq + 1) & 0xFF


def test_request_gives_up_after_bounded_retries(loop_link: Link) -> None:
    with pytest.raises(LinkError, match="no PONG from the firmware after 3 tries"):
        loop_link.ask(Ping(7), Pong)
    s = loop_link.stats
    assert (s.timeouts, s.retries, s.frames_tx) == (3, 2, 3)


def test_garbage_is_counted_and_the_next_frame_arrives(loop_link: Link) -> None:
    loop_link.port.write(b"\x05\x01\x02\x00" + b"\x11\x22\x33\x44\x55\x00")
    loop_link.send(Ping(9))
    assert loop_link.wait_for(lambda m: isinstance(m, Ping), 1.0) == Ping(9)
    s = loop_link.stats
    assert s.dropped_frames == 2 and s.frames_rx == 1


def test_listeners_see_every_message(loop_link: Link) -> None:
    seen: list[object] = []
    loop_link.listeners.append(seen.append)
    for n in range(5):
        loop_link.send(Ping(n))
    loop_link.wait_for(lambda m: m == Ping(4), 1.0)
    assert seen == [Ping(n) for n in range(5)]


def _peer_answering(code: int | None) -> tuple[Link, list[int]]:
    host, peer = memory_pair()
    from protocol import FrameDecoder

    dec = FrameDecoder()
    seqs: list[int] = []

    def pump() -> None:
        for f in dec.feed(peer.read(peer.in_waiting)):
            seqs.append(f.seq)
            reply = Ack(f.type, f.seq) if code is None else Nack(f.type, f.seq, code)
            peer.write(encode_message(reply, 0))

    return Link(host, pump=pump), seqs


def test_command_ack_and_nack() -> None:
    link, seqs = _peer_answering(None)
    link.command(SetMode(1))
    assert seqs == [0]
    link, _ = _peer_answering(NackCode.BUSY)
    with pytest.raises(NackError, match="NACK 8 \\(BUSY\\)") as info:
        link.command(SetMode(1))
    assert info.value.code == NackCode.BUSY


def test_a_damaged_reply_to_a_request_begun_early_is_resent_at_once() -> None:
    # The short path of finish_request reads once before the general path waits: a
    # damaged reply in that read must still count as a sign of loss there, so the
    # request is resent at once rather than waited out as silence (a timeout).
    host, peer = memory_pair()
    from protocol import FrameDecoder

    dec = FrameDecoder()
    answered: list[int] = []

    def pump() -> None:
        for f in dec.feed(peer.read(peer.in_waiting)):
            wire = bytearray(encode_message(Pong(Ping.STRUCT.parse(f.payload).nonce), len(answered)))
            if not answered:
                wire[2] ^= 0x40  # the first reply arrives damaged
            answered.append(f.seq)
            peer.write(bytes(wire))

    link = Link(host, pump=pump, reply_timeout=5.0)
    pending = link.send_request(Ping(11), lambda m: isinstance(m, Pong))
    assert link.finish_request(pending, "PONG") == Pong(11)
    s = link.stats
    assert answered == [0, 1]
    assert (s.dropped_frames, s.timeouts, s.retries) == (1, 0, 1)

