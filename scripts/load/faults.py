#!/usr/bin/python3
"""Fault tests against a real splatcastd on loopback, each bounded in count and time:

  ws        oversized, malformed and hostile WebSocket frames and messages, one connection each
  flood     an OSC flood (default 100k datagrams/s for 10 s, valid and garbage) at one listener
            while a phone drives another avatar: rate limiting and counters, nobody else hurt
  slow      slow readers and clients that hang up mid-frame among normal viewers
  term      SIGTERM during a recording: clean exit 0, a complete, parseable recording
  kill      SIGKILL during a recording (N times), restart on the same folder: the recordings
            parse, and the data lost is at most the last second before the kill
  all       everything above

Prints one JSON object per test and a final summary; exit code 1 if any test failed.
  scripts/load/faults.py all --out faults.json
"""
import argparse
import csv
import glob
import os
import random
import signal
import socket
import struct
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
from common import pb_len, pb_varint, ws_frame  # noqa: E402

VIEWERS = os.path.join(common.ROOT, "scripts", "load", "viewers.mjs")


def start(avatars=2, extra_server="", recording_dir="recordings", workdir=None, port=None,
          locked_room=False):
    yaml, phones = common.load_config(avatars=avatars, size=128, bitrate=500,
                                      extra_server=extra_server, recording_dir=recording_dir,
                                      locked_room=locked_room)
    s = common.Server(yaml, workdir=workdir, port=port).start()
    return s, phones


def viewer_check(server, seconds=6, viewers=4):
    """A few normal viewers for `seconds`: the server still serves everybody."""
    p = subprocess.run(["node", VIEWERS, "--port", str(server.port), "--room", "load", "--viewers",
                        str(viewers), "--seconds", str(seconds), "--warmup", "2"],
                       capture_output=True, text=True, timeout=seconds + 60)
    try:
        import json
        return json.loads(p.stdout.strip().splitlines()[-1])["reader"]
    except (ValueError, IndexError, KeyError):
        return {}


# ------------------------------------------------------------------------------------ ws
def ws_cases(max_bytes):
    join = common.join_room("load")
    big = b"\x0a" + b"\xff" * (max_bytes + 1000)
    cases = [
        # (name, list of raw byte chunks to send, expectation)
        ("text frame", [ws_frame(1, b"hello")], "error"),
        ("garbage protobuf", [ws_frame(2, b"\xff\xff\xff\xff\x0f")], "error"),
        ("empty message", [ws_frame(2, b"")], "error"),
        ("unknown room", [ws_frame(2, common.join_room("nope"))], "error"),
        ("bad token", [ws_frame(2, common.join_room("locked", token="wrong"))], "error"),
        ("6 bad tokens", [ws_frame(2, common.join_room("locked", token="x%d" % i))
                          for i in range(8)], "close"),
        ("good token", [ws_frame(2, common.join_room("locked", token="s3cret-room-token"))], "ok-room"),
        ("subscribe before join", [ws_frame(2, pb_len(3, pb_varint(1, 1)))], "error"),
        ("unknown stream", [ws_frame(2, join), ws_frame(2, pb_len(3, pb_varint(1, 999)))], "error"),
        ("NaN camera", [ws_frame(2, join), ws_frame(2, pb_len(5, pb_len(1, b"a0") + pb_len(
            2, b"\x0d" + struct.pack("<f", float("nan")))))], "error"),
        ("unknown blendshape", [ws_frame(2, join), ws_frame(2, pb_len(6, pb_len(1, b"a0") + pb_len(
            2, pb_len(1, pb_len(1, b"noSuchShape") + b"\x15" + struct.pack("<f", 0.5))) +
            pb_varint(3, 1)))], "error"),
        ("replay path traversal", [ws_frame(2, join), ws_frame(2, pb_len(12, pb_len(1, b"a0") + pb_len(
            2, b"../../etc/passwd")))], "error"),
        # JoinRoom.room = 0xff 0xfe: proto3 strings must be UTF-8, so the parse fails.
        ("20 invalid UTF-8 strings", [ws_frame(2, pb_len(1, pb_len(1, b"\xff\xfe")))
                                      for _ in range(20)], "error"),
        ("oversized message", [ws_frame(2, big)], "close"),
        ("oversized in fragments", [ws_frame(2, b"\x0a" * 30000, fin=False)] +
         [ws_frame(0, b"\x0a" * 30000, fin=False) for _ in range(4)] + [ws_frame(0, b"", fin=True)],
         "close"),
        ("length 2^63-1, then 70 KB", [ws_frame(2, b"", length_override=(1 << 63) - 1)[:10] +
                                      os.urandom(4 + 70000)], "close"),
        ("length 2^63-1, then silence", [ws_frame(2, b"", length_override=(1 << 63) - 1)[:10]],
         "any"),
        ("unmasked client frame", [ws_frame(2, join, mask=False)], "any"),
        ("reserved bits", [ws_frame(2, join, rsv=7)], "close"),
        ("unknown opcode 3", [ws_frame(3, b"x")], "close"),
        ("control frame > 125 bytes", [ws_frame(9, b"p" * 200)], "close"),
        ("continuation without start", [ws_frame(0, b"abc")], "close"),
        ("fragmented ping", [ws_frame(9, b"p", fin=False)], "close"),
        ("close with bad code", [ws_frame(8, struct.pack(">H", 999))], "close"),
        ("half a frame then hang up", [ws_frame(2, join)[:5]], "hangup"),
        ("25 bad messages", [ws_frame(2, b"\xff\xff\xff") for _ in range(25)], "close"),
        ("400 pings at once", [ws_frame(2, pb_len(10, pb_varint(1, 5))) for _ in range(400)],
         "ok"),
        ("3000 pings at once", [ws_frame(2, pb_len(10, pb_varint(1, 5))) for _ in range(3000)],
         "close"),
    ]
    return cases


def run_ws(args):
    max_bytes = 65536
    server, _ = start(avatars=1, locked_room=True)
    results = []
    try:
        for name, chunks, expect in ws_cases(max_bytes):
            got = {}
            try:
                sock, rest = common.ws_connect(server.port)
                send_error = None
                for c in chunks:
                    try:
                        sock.sendall(c)
                    except OSError as e:  # the server hung up on us part-way
                        send_error = str(e)
                        break
                if send_error:
                    got = {"closed_while_sending": send_error, "close_code": "tcp-closed"}
                    sock.close()
                elif expect == "hangup":
                    sock.close()
                    got = {"hung_up": True}
                else:
                    frames = common.ws_read_frames(sock, rest, timeout=2.0, limit=2000)
                    msgs = [p for op, p in frames if op == 2]
                    errors = [common.error_text(p) for p in msgs if 6 in common.server_fields(p)]
                    got = {"errors": len(errors), "first_error": errors[0] if errors else "",
                           "close_code": common.close_code(frames),
                           "pongs": sum(1 for p in msgs if 7 in common.server_fields(p)),
                           "rooms": sum(1 for p in msgs if 2 in common.server_fields(p))}
                    sock.close()
            except (OSError, ConnectionError) as e:
                got = {"exception": str(e)}
            alive = server.alive() and server.http("/healthz")[0] == 200
            if "UTF-8" in name:
                got["protobuf_log_lines"] = sum(1 for line in open(server.log_path, errors="replace")
                                                if "libprotobuf ERROR" in line)
            if expect == "error":
                ok = got.get("errors", 0) > 0
            elif expect == "close":
                ok = got.get("close_code") is not None
            elif expect == "ok":
                ok = got.get("pongs", 0) > 0 and got.get("close_code") is None
            elif expect == "ok-room":
                ok = got.get("rooms", 0) > 0 and got.get("errors", 0) == 0
            else:
                ok = True
            results.append({"case": name, "expect": expect, **got, "server_ok": alive,
                            "pass": bool(ok and alive)})
        # Handshakes that are not WebSocket at all.
        for name, req in [("no upgrade header", b"GET / HTTP/1.1\r\nHost: x\r\n\r\n"),
                          ("bad version", b"GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\n"
                           b"Connection: Upgrade\r\nSec-WebSocket-Key: AAAAAAAAAAAAAAAAAAAAAA==\r\n"
                           b"Sec-WebSocket-Version: 99\r\n\r\n"),
                          ("10 KB header line", b"GET /" + b"a" * 10000 + b" HTTP/1.1\r\n\r\n"),
                          ("binary junk", os.urandom(4096))]:
            s = socket.create_connection((common.LOOPBACK, server.port), timeout=3)
            try:
                s.sendall(req)
                s.settimeout(3)
                reply = s.recv(200)
            except OSError:
                reply = b""
            s.close()
            alive = server.alive() and server.http("/healthz")[0] == 200
            results.append({"case": name, "reply": reply.split(b"\r\n", 1)[0].decode(errors="replace"),
                            "server_ok": alive, "pass": alive})
        after = viewer_check(server, seconds=5, viewers=2)
        m = server.metrics()
        rc = server.stop()
    finally:
        server.stop()
    ok = all(r["pass"] for r in results) and (after.get("frames") or 0) > 0 and rc == 0
    return {"test": "ws", "pass": ok, "cases": results, "viewers_after": after,
            "protocol_errors": common.metric_sum(m, "splatcast_protocol_errors_total"),
            "exit_code": rc}


# --------------------------------------------------------------------------------- flood
def run_flood(args):
    server, phones = start(avatars=2)
    (_, flood_port), (legit_proto, legit_port) = phones[0], phones[1]
    phone = common.replay(common.PHONE_RECORDING, legit_proto, legit_port, seconds=args.flood_seconds + 30)
    time.sleep(2)
    sampler = common.Sampler(server.proc.pid, 0.5)
    sampler.start()
    viewers = subprocess.Popen(["node", VIEWERS, "--port", str(server.port), "--room", "load",
                                "--viewers", "4", "--seconds", str(args.flood_seconds + 4),
                                "--warmup", "2"], stdout=subprocess.PIPE, text=True)
    before = server.metrics()
    valid = common.join_room("x")  # placeholder replaced below
    w = b"/W\0\0,if\0" + struct.pack(">if", 24, 0.5)  # Face Cap /W 24 0.5
    packets = [w, os.urandom(40), b"#bundle\0" + os.urandom(24), b"/W\0\0,ff\0" + b"\x7f\xc0\0\0" * 2]
    sock = common.udp_socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 22)
    target = (common.LOOPBACK, flood_port)
    sent, t0 = 0, time.time()
    rate, dur = args.flood_rate, args.flood_seconds
    batch = 1000
    while True:
        now = time.time() - t0
        if now >= dur:
            break
        due = int(now * rate)
        while sent < due:
            for _ in range(batch):
                try:
                    sock.sendto(packets[sent & 3], target)
                except BlockingIOError:
                    pass
                except OSError:
                    pass
                sent += 1
        time.sleep(0.001)
    elapsed = time.time() - t0
    time.sleep(1)
    after = server.metrics()
    out, _ = viewers.communicate(timeout=120)
    sampler.stop()
    phone.terminate()
    try:
        import json
        view = json.loads(out.strip().splitlines()[-1])["reader"]
    except (ValueError, IndexError, KeyError):
        view = {}

    def delta(name, **labels):
        return common.metric_sum(after, name, **labels) - common.metric_sum(before, name, **labels)
    alive = server.alive()
    rc = server.stop()
    res = {
        "test": "flood", "sent": sent, "seconds": round(elapsed, 2), "rate_sent": round(sent / elapsed),
        "received_datagrams": delta("splatcast_ingest_datagrams_total", listener="phone0"),
        "rate_limited": delta("splatcast_ingest_errors_total", listener="phone0", reason="rate_limited"),
        "parse_errors": delta("splatcast_ingest_errors_total", listener="phone0", reason="parse"),
        "flooded_avatar_frames": delta("splatcast_ingest_frames_total", listener="phone0"),
        "legit_phone_frames": delta("splatcast_ingest_frames_total", listener="phone1"),
        "server_cpu": sampler.summary(), "viewers_during_flood": view,
        "server_alive": alive, "exit_code": rc,
    }
    res["kernel_or_socket_dropped"] = max(0, sent - res["received_datagrams"])
    res["pass"] = bool(alive and rc == 0 and res["legit_phone_frames"] > 0 and
                       (res["rate_limited"] > 0 or res["kernel_or_socket_dropped"] > 0) and
                       (view.get("delivery_min") or 0) >= 0.99)
    return res


# ---------------------------------------------------------------------------------- slow
def run_slow(args):
    server, phones = start(avatars=2, extra_server="stall_timeout_ms: 3000")
    for proto, port in phones:
        common.replay(common.PHONE_RECORDING, proto, port, seconds=args.slow_seconds + 30)
    p = subprocess.run(["node", VIEWERS, "--port", str(server.port), "--room", "load", "--viewers",
                        "20", "--slow", "10", "--drop", "10", "--seconds", str(args.slow_seconds)],
                       capture_output=True, text=True, timeout=args.slow_seconds + 60)
    import json
    try:
        view = json.loads(p.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        view = {}
    m = server.metrics()
    alive = server.alive()
    rc = server.stop()
    reader = view.get("reader", {})
    res = {"test": "slow", "viewers": view, "server_alive": alive, "exit_code": rc,
           "clients_dropped": common.metric_sum(m, "splatcast_clients_dropped_total"),
           "video_frames_dropped": common.metric_sum(m, "splatcast_video_frames_dropped_total")}
    res["pass"] = bool(alive and rc == 0 and (reader.get("delivery_min") or 0) >= 0.99 and
                       view.get("drop", {}).get("connects", 0) > 10)
    return res


# ------------------------------------------------------------------------- recordings
def start_recording(server, avatar="a0"):
    sock, rest = common.ws_connect(server.port)
    sock.sendall(ws_frame(2, common.join_room("load")))
    sock.sendall(ws_frame(2, pb_len(8, pb_len(1, avatar.encode()))))
    frames = common.ws_read_frames(sock, rest, timeout=1.0)
    got = any(8 in common.server_fields(p) for op, p in frames if op == 2)
    return sock, got


def read_recording(path):
    """Rows of a recording CSV; a torn last line (no newline) is reported, not counted."""
    with open(path, newline="") as f:
        text = f.read()
    lines = text.split("\n")
    torn = bool(lines and lines[-1] != "")
    rows = list(csv.reader(lines[1:-1] if len(lines) > 1 else []))
    header = lines[0].split(",") if lines else []
    return header, rows, torn


def parses(path):
    """Does splatcast itself accept the file? (`splatcast replay --frames 1` parses it first.)"""
    port = common.free_port(socket.SOCK_DGRAM)
    p = subprocess.run([common.binary("splatcast"), "replay", path, "--to", f"127.0.0.1:{port}",
                        "--as", "livelink", "--frames", "1", "--rate", "1000"],
                       capture_output=True, text=True, timeout=60)
    return p.returncode == 0, (p.stdout + p.stderr).strip().splitlines()[-1:] if p.returncode else []


def run_term(args):
    server, phones = start(avatars=1)
    proto, port = phones[0]
    phone = common.replay(common.PHONE_RECORDING, proto, port, seconds=60)
    time.sleep(1)
    sock, got = start_recording(server)
    time.sleep(args.record_seconds)
    t_term = time.monotonic()
    server.signal(signal.SIGTERM)
    try:
        rc = server.proc.wait(20)
    except subprocess.TimeoutExpired:
        rc = "timeout"
        server.proc.kill()
    phone.terminate()
    files = sorted(glob.glob(os.path.join(server.dir, "recordings", "*.csv")))
    res = {"test": "term", "recording_started": got, "exit_code": rc, "files": len(files)}
    if files:
        header, rows, torn = read_recording(files[-1])
        last_us = float(rows[-1][1]) if rows else 0
        ok, err = parses(files[-1])
        res.update({"rows": len(rows), "torn_last_line": torn, "parses": ok, "parse_error": err,
                    "header_columns": len(header),
                    "bad_rows": sum(1 for r in rows if len(r) != len(header)),
                    "lost_before_term_s": round(t_term - last_us / 1e6, 3) if rows else None})
        res["pass"] = bool(rc == 0 and got and ok and not torn and res["bad_rows"] == 0 and
                           res["lost_before_term_s"] is not None and res["lost_before_term_s"] < 0.5)
    else:
        res["pass"] = False
    return res


def run_kill(args):
    workdir = None
    port = None
    cycles = []
    for i in range(args.kill_cycles):
        server, phones = start(avatars=1, workdir=workdir, port=port)
        workdir, port = server.dir, server.port
        proto, uport = phones[0]
        phone = common.replay(common.PHONE_RECORDING, proto, uport, seconds=60)
        time.sleep(1)
        before = set(glob.glob(os.path.join(workdir, "recordings", "*.csv")))
        sock, got = start_recording(server)
        # Kill at a random point of the flush period.
        time.sleep(args.record_seconds + random.random())
        t_kill = time.monotonic()
        server.signal(signal.SIGKILL)
        server.proc.wait(10)
        phone.terminate()
        phone.wait(5)
        sock.close()
        new = sorted(set(glob.glob(os.path.join(workdir, "recordings", "*.csv"))) - before)
        cycle = {"cycle": i + 1, "recording_started": got, "files": len(new)}
        if new:
            header, rows, torn = read_recording(new[-1])
            last_us = float(rows[-1][1]) if rows and len(rows[-1]) > 1 else 0
            ok, err = parses(new[-1])
            cycle.update({"rows": len(rows), "torn_last_line": torn, "parses": ok,
                          "parse_error": err,
                          "lost_s": round(t_kill - last_us / 1e6, 3) if last_us else None})
        cycles.append(cycle)
    # Restart on the same folder: it starts and serves, and replays a killed recording.
    server, phones = start(avatars=1, workdir=workdir, port=port)
    restarted = server.alive() and server.http("/healthz")[0] == 200
    names = sorted(os.path.basename(p) for p in glob.glob(os.path.join(workdir, "recordings", "*.csv")))
    replay_ok = None
    if names:
        sock, rest = common.ws_connect(server.port)
        sock.sendall(ws_frame(2, common.join_room("load")))
        sock.sendall(ws_frame(2, pb_len(12, pb_len(1, b"a0") + pb_len(2, names[0].encode()))))
        frames = common.ws_read_frames(sock, rest, timeout=1.5)
        errs = [common.error_text(p) for op, p in frames if op == 2 and 6 in common.server_fields(p)]
        replay_ok = not errs
        sock.close()
    rc = server.stop()
    lost = [c["lost_s"] for c in cycles if c.get("lost_s") is not None]
    res = {"test": "kill", "cycles": cycles, "restart_serves": restarted, "replay_after_restart_ok": replay_ok,
           "lost_s_max": max(lost) if lost else None, "exit_code_after_restart": rc}
    res["pass"] = bool(restarted and replay_ok and rc == 0 and lost and len(lost) == len(cycles) and
                       max(lost) <= 1.0 and all(c.get("parses") for c in cycles))
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("test", choices=["ws", "flood", "slow", "term", "kill", "all"])
    ap.add_argument("--flood-rate", type=int, default=100000)
    ap.add_argument("--flood-seconds", type=float, default=10)
    ap.add_argument("--slow-seconds", type=float, default=30)
    ap.add_argument("--record-seconds", type=float, default=3)
    ap.add_argument("--kill-cycles", type=int, default=5)
    ap.add_argument("--out")
    a = ap.parse_args()
    tests = ["ws", "flood", "slow", "term", "kill"] if a.test == "all" else [a.test]
    results = []
    for t in tests:
        r = globals()["run_" + t](a)
        print(f"{t}: {'PASS' if r['pass'] else 'FAIL'}", file=sys.stderr)
        results.append(r)
    common.write_json(a.out, {"results": results, "pass": all(r["pass"] for r in results)})
    return 0 if all(r["pass"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
