"""Shared helpers of the load and fault scripts: start splatcastd on loopback, sample its CPU
and memory, read /metrics, send UDP, speak just enough WebSocket. Standard library only
(Debian's /usr/bin/python3). Everything is bounded: every wait has a timeout and every child
process is stopped on exit."""
import atexit
import base64
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LOOPBACK = "127.0.0.1"
_children = []


def binary(name):
    """splatcastd / splatcast from $SPLATCASTD / $SPLATCAST, else $BUILD_DIR (default build)."""
    env = {"splatcastd": "SPLATCASTD", "splatcast": "SPLATCAST"}[name]
    if os.environ.get(env):
        return os.path.abspath(os.environ[env])
    build = os.environ.get("BUILD_DIR", os.path.join(ROOT, "build"))
    path = os.path.join(build, "server" if name == "splatcastd" else "tools", name)
    if not os.access(path, os.X_OK):
        sys.exit(f"{path} not found: build first (make build) or set {env}=/path/to/{name}")
    return path


def free_port(kind=socket.SOCK_STREAM):
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def spawn(cmd, **kw):
    p = subprocess.Popen(cmd, **kw)
    _children.append(p)
    return p


def _stop_children():
    for p in _children:
        if p.poll() is None:
            p.terminate()
    deadline = time.time() + 5
    for p in _children:
        try:
            p.wait(max(0.1, deadline - time.time()))
        except subprocess.TimeoutExpired:
            p.kill()


atexit.register(_stop_children)
signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))


class Server:
    """splatcastd with a YAML config in its own scratch folder, on 127.0.0.1 and a free port."""

    def __init__(self, yaml_text, workdir=None, extra=(), port=None):
        self.dir = workdir or tempfile.mkdtemp(prefix="splatcast-load-")
        os.makedirs(self.dir, exist_ok=True)
        self.config = os.path.join(self.dir, "config.yaml")
        with open(self.config, "w") as f:
            f.write(yaml_text)
        self.extra = list(extra)
        self.port = port or free_port()
        self.proc = None
        self.log_path = os.path.join(self.dir, "splatcastd.log")

    def start(self, timeout=60):
        ready = os.path.join(self.dir, "ready")
        if os.path.exists(ready):
            os.remove(ready)
        self.log = open(self.log_path, "ab")
        self.proc = spawn([binary("splatcastd"), "--config", self.config, "--port", str(self.port),
                           "--bind", LOOPBACK, "--ready-file", ready] + self.extra,
                          cwd=self.dir, stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"splatcastd exited with {self.proc.returncode}:\n" + self.tail())
            if os.path.exists(ready) and "port=" in open(ready).read():
                return self
            time.sleep(0.05)
        raise RuntimeError("splatcastd did not become ready:\n" + self.tail())

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig):
        self.proc.send_signal(sig)

    def stop(self, timeout=20):
        if not self.alive():
            return self.proc.returncode if self.proc else None
        self.proc.terminate()
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return -9

    def tail(self, n=30):
        try:
            return "".join(open(self.log_path, errors="replace").readlines()[-n:])
        except OSError:
            return ""

    def http(self, path, timeout=5):
        try:
            with urllib.request.urlopen(f"http://{LOOPBACK}:{self.port}{path}", timeout=timeout) as r:
                return r.status, r.read().decode(errors="replace")
        except urllib.error.HTTPError as e:
            return e.code, ""
        except OSError:
            return 0, ""

    def metrics(self):
        status, body = self.http("/metrics")
        return parse_metrics(body) if status == 200 else {}


def parse_metrics(text):
    """Prometheus text -> {"name{labels}": value}."""
    out = {}
    for line in text.splitlines():
        if not line or line.startswith("#"):
            continue
        key, _, value = line.rpartition(" ")
        try:
            out[key] = float(value)
        except ValueError:
            pass
    return out


def metric_sum(metrics, name, **labels):
    """Sum of the series of family `name` whose labels include `labels`."""
    total = 0.0
    for key, v in metrics.items():
        fam = key.split("{", 1)[0]
        if fam != name:
            continue
        if all(f'{k}="{val}"' in key for k, val in labels.items()):
            total += v
    return total


class Sampler(threading.Thread):
    """Samples a process's CPU (all threads, % of one core) and RSS every `interval` seconds."""

    def __init__(self, pid, interval=1.0, csv_path=None, extra=None):
        super().__init__(daemon=True)
        self.pid, self.interval, self.csv_path, self.extra = pid, interval, csv_path, extra
        self.samples = []  # (t, cpu_percent, rss_mb, extra...)
        self._halt = threading.Event()
        self.hz = os.sysconf("SC_CLK_TCK")

    def _read(self):
        with open(f"/proc/{self.pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        ticks = int(fields[11]) + int(fields[12])
        rss = 0
        with open(f"/proc/{self.pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    rss = int(line.split()[1]) / 1024
        return ticks, rss

    def run(self):
        t0 = time.time()
        try:
            last_ticks, _ = self._read()
        except OSError:
            return
        last_t = time.time()
        out = open(self.csv_path, "w") if self.csv_path else None
        header = False
        while not self._halt.wait(self.interval):
            try:
                ticks, rss = self._read()
            except OSError:
                break
            now = time.time()
            cpu = 100.0 * (ticks - last_ticks) / self.hz / max(1e-6, now - last_t)
            last_ticks, last_t = ticks, now
            extra = self.extra() if self.extra else {}
            self.samples.append((now - t0, cpu, rss, extra))
            if out:
                if not header:
                    out.write(",".join(["t_s", "cpu_percent", "rss_mb"] + list(extra)) + "\n")
                    header = True
                out.write(",".join([f"{now - t0:.1f}", f"{cpu:.1f}", f"{rss:.1f}"] +
                                   [str(v) for v in extra.values()]) + "\n")
                out.flush()
        if out:
            out.close()

    def stop(self):
        self._halt.set()
        self.join(5)

    def summary(self):
        if not self.samples:
            return {}
        cpus = [s[1] for s in self.samples]
        rss = [s[2] for s in self.samples]
        return {"cpu_percent_mean": round(sum(cpus) / len(cpus), 1),
                "cpu_percent_max": round(max(cpus), 1),
                "rss_mb_start": round(rss[0], 1), "rss_mb_peak": round(max(rss), 1),
                "rss_mb_end": round(rss[-1], 1), "samples": len(rss)}


# ---- A minimal WebSocket client for hostile tests (raw frames on purpose).
def ws_connect(port, timeout=5, protocol="splatcast.v1"):
    s = socket.create_connection((LOOPBACK, port), timeout=timeout)
    key = base64.b64encode(os.urandom(16)).decode()
    req = (f"GET / HTTP/1.1\r\nHost: {LOOPBACK}:{port}\r\nUpgrade: websocket\r\n"
           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n")
    if protocol:
        req += f"Sec-WebSocket-Protocol: {protocol}\r\n"
    s.sendall((req + "\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(4096)
        if not chunk:
            raise ConnectionError("closed during handshake")
        head += chunk
    status = head.split(b"\r\n", 1)[0]
    if b" 101" not in status:
        raise ConnectionError(status.decode(errors="replace"))
    return s, head.split(b"\r\n\r\n", 1)[1]


def ws_frame(opcode, payload, fin=True, mask=True, length_override=None, rsv=0):
    b0 = (0x80 if fin else 0) | (rsv << 4) | opcode
    n = len(payload) if length_override is None else length_override
    if n < 126:
        head = bytes([b0, (0x80 if mask else 0) | n])
    elif n < 65536:
        head = bytes([b0, (0x80 if mask else 0) | 126]) + struct.pack(">H", n)
    else:
        head = bytes([b0, (0x80 if mask else 0) | 127]) + struct.pack(">Q", n)
    if not mask:
        return head + payload
    key = os.urandom(4)
    return head + key + bytes(c ^ key[i & 3] for i, c in enumerate(payload))


def ws_read_frames(sock, buf=b"", timeout=2.0, limit=100):
    """Reads frames until timeout/close: [(opcode, payload)]; a close frame ends the list."""
    frames = []
    sock.settimeout(0.2)
    deadline = time.time() + timeout
    while time.time() < deadline and len(frames) < limit:
        while len(buf) >= 2:
            n = buf[1] & 127
            off = 2
            if n == 126:
                if len(buf) < 4:
                    break
                n, off = struct.unpack(">H", buf[2:4])[0], 4
            elif n == 127:
                if len(buf) < 10:
                    break
                n, off = struct.unpack(">Q", buf[2:10])[0], 10
            if len(buf) < off + n:
                break
            frames.append((buf[0] & 15, buf[off:off + n]))
            buf = buf[off + n:]
            if frames[-1][0] == 8:
                return frames
        try:
            chunk = sock.recv(65536)
        except socket.timeout:
            continue
        except OSError:
            frames.append((-1, b""))
            return frames
        if not chunk:
            frames.append((-1, b""))  # TCP closed
            return frames
        buf += chunk
    return frames


def close_code(frames):
    for op, payload in frames:
        if op == 8 and len(payload) >= 2:
            return struct.unpack(">H", payload[:2])[0]
        if op == 8:
            return 1005
        if op == -1:
            return "tcp-closed"
    return None


# ---- protobuf bits for hand-made client messages.
def varint(n):
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def pb_len(num, payload):
    return varint((num << 3) | 2) + varint(len(payload)) + payload


def pb_varint(num, v):
    return varint(num << 3) + varint(v)


def join_room(room, token="", name="fault"):
    body = pb_len(1, room.encode()) + (pb_len(2, token.encode()) if token else b"") + \
        pb_len(3, name.encode())
    return pb_len(1, body)


def server_fields(buf):
    """Top-level field numbers of a ServerMessage (1 welcome, 2 room_state, 4 video_chunk, 6 error)."""
    out, p = [], 0
    try:
        while p < len(buf):
            key, shift = 0, 0
            while True:
                b = buf[p]
                p += 1
                key |= (b & 0x7F) << shift
                shift += 7
                if not b & 0x80:
                    break
            num, wire = key >> 3, key & 7
            if wire == 0:
                while buf[p] & 0x80:
                    p += 1
                p += 1
            elif wire == 2:
                n, shift = 0, 0
                while True:
                    b = buf[p]
                    p += 1
                    n |= (b & 0x7F) << shift
                    shift += 7
                    if not b & 0x80:
                        break
                p += n
            elif wire == 1:
                p += 8
            elif wire == 5:
                p += 4
            else:
                break
            out.append(num)
    except IndexError:
        pass
    return out


def pb_fields(buf):
    """[(field number, wire type, value)] of one protobuf message (varints, bytes, fixed)."""
    out, p = [], 0

    def varint_at(p):
        v, shift = 0, 0
        while True:
            b = buf[p]
            p += 1
            v |= (b & 0x7F) << shift
            shift += 7
            if not b & 0x80:
                return v, p
    try:
        while p < len(buf):
            key, p = varint_at(p)
            num, wire = key >> 3, key & 7
            if wire == 0:
                v, p = varint_at(p)
            elif wire == 2:
                n, p = varint_at(p)
                v, p = buf[p:p + n], p + n
            elif wire == 1:
                v, p = buf[p:p + 8], p + 8
            elif wire == 5:
                v, p = buf[p:p + 4], p + 4
            else:
                break
            out.append((num, wire, v))
    except IndexError:
        pass
    return out


def error_text(buf):
    """The message string of a ServerMessage.error, or ''."""
    for num, wire, v in pb_fields(buf):
        if num == 6 and wire == 2:
            for n2, w2, v2 in pb_fields(v):
                if n2 == 2 and w2 == 2:
                    return v2.decode(errors="replace")
    return ""


def udp_socket():
    return socket.socket(socket.AF_INET, socket.SOCK_DGRAM)


def write_json(path, obj):
    if path:
        with open(path, "w") as f:
            json.dump(obj, f, indent=2)
    print(json.dumps(obj, indent=2))


def load_config(room="load", avatars=4, fps=30, size=256, bitrate=1000, listeners=True,
                recording_dir="recordings", extra_server="", locked_room=False):
    """A room of synthetic avatars, one mocap listener per avatar (one protocol each).
    Returns (yaml, [(protocol, udp_port)] per avatar)."""
    protocols = ["facecap", "vmc", "livelink", "ifacialmocap"]
    lines = ["server:", "  static_dir: \"\"", "  stats_interval_s: 10"]
    lines += ["  " + l for l in extra_server.splitlines() if l.strip()]
    lines += ["render:", f"  fps: {fps}", f"  width: {size}", f"  height: {size}",
              "encode:", f"  bitrate_kbps: {bitrate}", "  jpeg: false",
              "recording:", f"  dir: {recording_dir}", "log:", "  level: info",
              "rooms:", f"  - id: {room}", "    avatars:"]
    for i in range(avatars):
        lines += [f"      - id: a{i}", "        source: synthetic"]
    if locked_room:  # a room with a token, for the bad-token tests
        lines += ["  - id: locked", "    token: s3cret-room-token", "    avatars:",
                  "      - id: locked0", "        source: synthetic"]
    phones = []
    if listeners:
        lines += ["ingest:", "  listeners:"]
        for i in range(avatars):
            port = free_port(socket.SOCK_DGRAM)
            phones.append((protocols[i % 4], port))
            lines += [f"    - name: phone{i}", f"      protocol: {protocols[i % 4]}",
                      f"      address: {LOOPBACK}", f"      port: {port}", f"      avatar: a{i}"]
    return "\n".join(lines) + "\n", phones


def replay(recording, protocol, port, seconds=None, rate=60, frames=0):
    """`splatcast replay` as a phone, looping (bounded by `frames` or killed by the caller)."""
    cmd = [binary("splatcast"), "replay", recording, "--to", f"{LOOPBACK}:{port}", "--as",
           protocol, "--rate", str(rate), "--loop"]
    if frames:
        cmd += ["--frames", str(frames)]
    elif seconds:
        cmd += ["--frames", str(int(seconds * rate))]
    return spawn(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


PHONE_RECORDING = os.path.join(ROOT, "tests", "data", "dataset", "llf_small.csv")


def which(name):
    return shutil.which(name)
