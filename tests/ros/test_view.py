"""``depthnav view`` through a real Foxglove WebSocket (foxglove-sdk server, loopback).

A minimal WebSocket client written here (RFC 6455 framing, the foxglove.sdk.v1
subprotocol) subscribes ``/scan`` and ``/mount``; the protobuf LaserScan is decoded by hand.
Truth: a wall 2.0 m ahead of the given mount reads 2.0 m straight ahead.
"""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from PIL import Image

from depthnav import CameraModel, SensorMount
from tests._helpers.render import render_m, to_u16
from tests.ros._middleware import REPO, free_port


class WsClient:
    def __init__(self, port: int, timeout: float = 10.0) -> None:
        end = time.monotonic() + timeout
        while True:
            try:
                self.s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)
        key = base64.b64encode(os.urandom(16)).decode()
        self.s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                        "Sec-WebSocket-Version: 13\r\n"
                        "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())
        buf = b""
        while b"\r\n\r\n" not in buf:
            buf += self.s.recv(4096)
        head, self.buf = buf.split(b"\r\n\r\n", 1)
        assert b" 101 " in head.split(b"\r\n")[0], head

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.s.recv(65536)
            if not chunk:
                raise EOFError
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self) -> tuple[int, bytes]:
        b0, b1 = self._read(2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack(">H", self._read(2))[0]
        elif n == 127:
            n = struct.unpack(">Q", self._read(8))[0]
        return b0 & 0x0F, self._read(n)

    def send_text(self, text: str) -> None:
        data = text.encode()
        mask = os.urandom(4)
        head = bytes([0x81]) + (bytes([0x80 | len(data)]) if len(data) < 126
                                else bytes([0x80 | 126]) + struct.pack(">H", len(data)))
        self.s.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))


def _fields(buf: bytes) -> dict[int, list]:
    """Top-level protobuf fields: number -> values (varint int, fixed64/32 bytes, bytes)."""
    out: dict[int, list] = {}
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        num, wt = key >> 3, key & 7
        if wt == 0:
            v, i = _varint(buf, i)
        elif wt == 1:
            v, i = buf[i:i + 8], i + 8
        elif wt == 5:
            v, i = buf[i:i + 4], i + 4
        else:
            n, i = _varint(buf, i)
            v, i = buf[i:i + n], i + n
        out.setdefault(num, []).append((wt, v))
    return out


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = val = 0
    while True:
        b = buf[i]
        i += 1
        val |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return val, i


def test_view_streams_scan_and_mount_to_a_websocket_client(tmp_path):
    pytest.importorskip("foxglove", reason="foxglove-sdk not installed (pip 'depthnav[view]')")
    cam = CameraModel(160, 120, 143.0, 143.0, 79.5, 59.5)
    mount = SensorMount.from_degrees(0.8, 25.0)
    frame = to_u16(render_m(cam, mount, boxes=[(2.0, 2.5, -3.0, 3.0, 0.0, 1.5)]))
    (tmp_path / "frames").mkdir()
    for k in range(2):
        Image.fromarray(frame).save(tmp_path / "frames" / f"{k:03d}.png")
    info = cam.to_camera_info()
    (tmp_path / "cam.yaml").write_text(yaml.safe_dump(
        {"image_width": 160, "image_height": 120, "distortion_model": "plumb_bob",
         "camera_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in
                                                           np.ravel(info["k"])]},
         "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0.0] * 5}}))
    port = free_port()
    p = subprocess.Popen([sys.executable, "-m", "depthnav.cli.main", "view",
                          str(tmp_path / "frames"), "--camera-info", str(tmp_path / "cam.yaml"),
                          "--height", "0.8", "--tilt", "25", "--port", str(port), "--rate", "20",
                          "--loop", "--frames", "200", "--exit-at-end"],
                         cwd=str(REPO), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         stdin=subprocess.DEVNULL)
    try:
        ws = WsClient(port)
        ws.s.settimeout(10)
        chans: dict[str, dict] = {}
        end = time.monotonic() + 10
        while len(chans) < 5 and time.monotonic() < end:
            op, data = ws.recv()
            if op == 1:
                msg = json.loads(data)
                if msg.get("op") == "advertise":
                    chans.update({c["topic"]: c for c in msg["channels"]})
        assert {"/scan", "/depth", "/debug_image", "/tf", "/mount"} <= set(chans)
        assert chans["/scan"]["schemaName"] == "foxglove.LaserScan"
        ws.send_text(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": 1, "channelId": chans["/scan"]["id"]},
            {"id": 2, "channelId": chans["/mount"]["id"]}]}))
        got: dict[int, bytes] = {}
        end = time.monotonic() + 15
        while len(got) < 2 and time.monotonic() < end:
            op, data = ws.recv()
            if op == 2 and data[0] == 0x01:
                sub_id = struct.unpack_from("<I", data, 1)[0]
                got[sub_id] = data[13:]
    finally:
        p.kill()
        p.wait(10)
    mount_doc = json.loads(got[2])
    assert mount_doc["height_m"] == pytest.approx(0.8) and mount_doc["tilt_deg"] == \
        pytest.approx(25.0)
    f = _fields(got[1])
    start = struct.unpack("<d", f[4][0][1])[0]
    end_angle = struct.unpack("<d", f[5][0][1])[0]
    ranges = np.frombuffer(f[6][0][1], "<f8")
    inc = (end_angle - start) / (len(ranges) - 1)
    i0 = round(-start / inc)
    assert ranges[i0] == pytest.approx(2.0, abs=0.01)


def test_view_streams_the_simulator_and_rejects_no_source():
    pytest.importorskip("foxglove", reason="foxglove-sdk not installed (pip 'depthnav[view]')")
    run = [sys.executable, "-m", "depthnav.cli.main", "view"]
    out = subprocess.run([*run, "--sim", "table_room", "--height", "0.8", "--tilt", "25",
                          "--frames", "3", "--exit-at-end", "--port", "0", "--rate", "50"],
                         cwd=str(REPO), capture_output=True, text=True, timeout=120,
                         stdin=subprocess.DEVNULL)
    assert out.returncode == 0, out.stderr
    assert "streamed 3 frames" in out.stdout and "ws://127.0.0.1:" in out.stdout
    bad = subprocess.run([*run, "--port", "0"], cwd=str(REPO), capture_output=True, text=True,
                         timeout=60, stdin=subprocess.DEVNULL)
    assert bad.returncode == 2
    assert bad.stderr.strip() == ("depthnav: error: give a SOURCE (bag, folder, frames) or "
                                  "--sim SCENE, not both")
