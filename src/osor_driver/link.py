"""A protocol-v1 session with the valve controller over any pyserial URL.

``serial.serial_for_url`` makes a pty path (the simulated hand), ``loop://`` and ``/dev/ttyUSB0``
one code path; the link cannot tell which it talks to. Reads take what is waiting (never a fixed
count, which would wait for the timeout), writes are serialised by a lock so the read thread
(heartbeats) and ROS callbacks (setpoints) can both send. Where the port has a file descriptor
both go straight to it, as pyserial itself does, without its per-call overhead.
"""

from __future__ import annotations

import contextlib
import io
import os
import select
import threading
import time
from dataclasses import dataclass

import serial

from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS
from osor_protocol.errors import MessageError
from osor_protocol.frames import SEQ_MODULO, DecoderStats, FrameDecoder, encode_frame
from osor_protocol.messages import PROTOCOL_VERSION, Codec, Hello, HelloAck, Message, Nack, TelemetryPayload

READ_TIMEOUT_S = 0.02
WRITE_TIMEOUT_S = 1.0


class LinkError(RuntimeError):
    """The controller cannot be reached or does not speak a compatible protocol."""


@dataclass
class LinkStats:
    """Counters beyond the frame decoder's: undecodable messages, lost frames, NACKs."""

    message_errors: int = 0
    frames_lost: int = 0  # gaps in the controller's sequence numbers
    nacks: int = 0
    frames_sent: int = 0


class ControllerLink:
    """An open serial port with a completed handshake."""

    def __init__(self, url: str, baudrate: int = 2_000_000, write_timeout_s: float = WRITE_TIMEOUT_S) -> None:
        self.url = url
        self.baudrate = baudrate
        self.write_timeout_s = write_timeout_s
        self.codec = Codec(NUM_CHAMBERS, NUM_IMUS)
        self.decoder = FrameDecoder()
        self.stats = LinkStats()
        self.last_nack: Nack | None = None
        self._port: serial.SerialBase | None = None
        self.low_latency = False  # whether the open port accepted low-latency mode
        self._fd: int | None = None  # the port's file descriptor, where it has one (pty, tty)
        self._write_lock = threading.Lock()
        self._tx_seq = 0
        self._rx_seq: int | None = None

    @property
    def decoder_stats(self) -> DecoderStats:
        return self.decoder.stats

    def open(self, handshake_timeout_s: float = 2.0) -> HelloAck:
        """Open the port, discard stale input, say HELLO and return the controller's HELLO_ACK."""
        try:
            self._port = serial.serial_for_url(
                self.url, baudrate=self.baudrate, timeout=READ_TIMEOUT_S, write_timeout=self.write_timeout_s
            )
        except (serial.SerialException, ValueError) as error:
            raise LinkError(f"cannot open {self.url!r}: {error}") from None
        self._port.reset_input_buffer()
        self.low_latency = self._request_low_latency()
        try:
            self._fd = self._port.fileno()
            os.set_blocking(self._fd, False)  # pyserial opens it so; reads and writes rely on it
        except (AttributeError, io.UnsupportedOperation):  # loop:// and other URL handlers
            self._fd = None
        deadline = time.monotonic() + handshake_timeout_s
        next_hello = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_hello:
                self.send(Hello(PROTOCOL_VERSION))
                next_hello = time.monotonic() + 0.25
            for message in self.read():
                if isinstance(message, HelloAck):
                    self._check_identity(message)
                    return message
        self.close()
        raise LinkError(f"no HELLO_ACK from {self.url!r} within {handshake_timeout_s} s")

    def _request_low_latency(self) -> bool:
        """Ask the serial driver for low-latency mode (ASYNC_LOW_LATENCY, as ``setserial low_latency``
        does); returns whether the port accepted it. An FTDI adapter then forwards what it received
        after 1 ms instead of its default 16-ms latency timer. A pty or ``loop://`` has no such
        setting, and the link works the same without it."""
        request = getattr(self._port, "set_low_latency_mode", None)
        if request is None:
            return False
        try:
            request(True)
        except (ValueError, NotImplementedError, OSError):  # ENOTTY on a pty; no TIOCSSERIAL support
            return False
        return True

    def _check_identity(self, ack: HelloAck) -> None:
        if ack.protocol_version != PROTOCOL_VERSION:
            raise LinkError(f"controller speaks protocol v{ack.protocol_version}, this driver v{PROTOCOL_VERSION}")
        if (ack.num_channels, ack.num_imus) != (NUM_CHAMBERS, NUM_IMUS):
            raise LinkError(
                f"controller reports {ack.num_channels} channels and {ack.num_imus} IMUs; "
                f"the OSOR hand has {NUM_CHAMBERS} and {NUM_IMUS}"
            )

    def read(self) -> list[Message | TelemetryPayload]:
        """Messages from whatever bytes are waiting (waits up to READ_TIMEOUT_S for the first byte).

        Telemetry comes length-checked but undecoded, for ``Codec.decode_telemetry_batch``."""
        data = self._read_waiting()
        messages: list[Message | TelemetryPayload] = []
        for frame in self.decoder.feed(data):
            if self._rx_seq is not None:
                self.stats.frames_lost += (frame.seq - self._rx_seq - 1) % SEQ_MODULO
            self._rx_seq = frame.seq
            try:
                message = self.codec.decode_lazily(frame.msg_type, frame.payload)
            except MessageError:
                self.stats.message_errors += 1
                continue
            if isinstance(message, Nack):
                self.stats.nacks += 1
                self.last_nack = message
            messages.append(message)
        return messages

    def _read_waiting(self) -> bytes:
        """Every byte waiting, once the first has arrived: one pass per frame written at once.

        A port with a file descriptor is read as pyserial itself reads it (select, then os.read),
        without its per-call overhead, which at 1 kHz was a fifth of the driver's CPU; asking for a
        fixed count would wait for the timeout, asking byte by byte would cost a pass per byte."""
        port = self._require_port()
        if self._fd is None:
            data = port.read(1)
            waiting = port.in_waiting
            return data + port.read(waiting) if waiting else data
        if not select.select([self._fd], [], [], READ_TIMEOUT_S)[0]:
            return b""
        try:
            data = os.read(self._fd, 65536)
        except BlockingIOError:  # a spurious wake-up (the port is non-blocking)
            return b""
        if not data:  # readable but empty: the other end is gone (pyserial raises the same)
            raise LinkError(f"{self.url!r} reports data but returned none (device disconnected?)")
        return data

    def send(self, message: Message) -> None:
        """Encode and write one message; thread safe. Raises LinkError if the controller has not
        taken it within the write timeout (it stopped reading), OSError if the port failed."""
        port = self._require_port()
        msg_type, payload = self.codec.encode(message)
        with self._write_lock:
            self._tx_seq = (self._tx_seq + 1) % SEQ_MODULO
            frame = encode_frame(msg_type, self._tx_seq, payload)
            if self._fd is None:
                port.write(frame)
            else:
                self._write_all(frame)
            self.stats.frames_sent += 1

    def _write_all(self, frame: bytes) -> None:
        """Every byte of a frame to the port's file descriptor (hold the write lock).

        pyserial's write selects for writability after every write, a complete one too: a second
        system call per frame (6-9 us per write against 1.6-2 here, hot). Here a select happens
        only when the output buffer is full."""
        assert self._fd is not None
        unsent = memoryview(frame)
        deadline_s = None
        while True:
            with contextlib.suppress(BlockingIOError):
                unsent = unsent[os.write(self._fd, unsent) :]
            if not unsent:
                return
            now_s = time.monotonic()
            deadline_s = now_s + self.write_timeout_s if deadline_s is None else deadline_s
            if now_s >= deadline_s or not select.select([], [self._fd], [], deadline_s - now_s)[1]:
                raise LinkError(
                    f"{self.url!r} took no output for {self.write_timeout_s} s ({len(unsent)} bytes unsent): "
                    "the controller stopped reading"
                )

    def close(self) -> None:
        with self._write_lock:
            if self._port is not None:
                self._port.close()
                self._port, self._fd = None, None

    def _require_port(self) -> serial.SerialBase:
        if self._port is None:
            raise LinkError(f"link to {self.url!r} is not open")
        return self._port
