#!/usr/bin/python3
"""Load test on loopback: one splatcastd, a room of synthetic avatars, N phones (`splatcast
replay --loop`, one protocol each) and V viewers (scripts/load/viewers.mjs, one Node process),
plus a few decoding `splatcast client`s for the decoded latency. Optional misbehaving viewers
(--slow, --drop) that must hurt nobody. Stops by itself after --seconds; prints a JSON summary
(frame delivery per reading viewer, latency p50/p99, server CPU and RSS peak, /metrics).

  scripts/load/load.py --viewers 200 --phones 4 --seconds 600 --out load.json
Environment: BUILD_DIR (default build) or SPLATCASTD / SPLATCAST for the binaries.
Exit code 0 when every reading viewer got >= --min-delivery of its frames and the server
survived and shut down cleanly.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--viewers", type=int, default=200)
    ap.add_argument("--phones", type=int, default=4, help="avatars, one phone each (1..4)")
    ap.add_argument("--seconds", type=float, default=600)
    ap.add_argument("--fps", type=int, default=30)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--bitrate", type=int, default=1000)
    ap.add_argument("--slow", type=int, default=0, help="viewers that stop reading")
    ap.add_argument("--drop", type=int, default=0, help="viewers that hang up mid-frame, repeatedly")
    ap.add_argument("--decoders", type=int, default=2, help="decoding splatcast clients")
    ap.add_argument("--min-delivery", type=float, default=0.99)
    ap.add_argument("--csv", help="server CPU/RSS samples, one a second")
    ap.add_argument("--out", help="write the JSON summary here too")
    ap.add_argument("--extra-server", default="", help="extra 'key: value' lines under server:")
    a = ap.parse_args()
    if not 1 <= a.phones <= 4:
        sys.exit("--phones: 1..4")
    if a.seconds > 3 * 3600:
        sys.exit("--seconds: at most 3 hours")

    yaml, phones = common.load_config(avatars=a.phones, fps=a.fps, size=a.size, bitrate=a.bitrate,
                                      extra_server=a.extra_server)
    server = common.Server(yaml).start()
    print(f"splatcastd pid {server.proc.pid} port {server.port}, dir {server.dir}", file=sys.stderr)
    sampler = common.Sampler(server.proc.pid, 1.0, a.csv)
    sampler.start()
    for proto, port in phones:
        common.replay(common.PHONE_RECORDING, proto, port, seconds=a.seconds + 10)
    time.sleep(1)
    viewers = common.spawn(["node", os.path.join(common.ROOT, "scripts", "load", "viewers.mjs"),
                            "--port", str(server.port), "--room", "load", "--viewers", str(a.viewers),
                            "--slow", str(a.slow), "--drop", str(a.drop), "--seconds", str(a.seconds)],
                           stdout=subprocess.PIPE, text=True)
    decoders = []
    for i in range(a.decoders):
        decoders.append(common.spawn([common.binary("splatcast"), "client",
                                      f"ws://127.0.0.1:{server.port}", "--room", "load",
                                      "--seconds", str(max(5, a.seconds - 8))],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    mid_metrics = {}
    try:
        out, _ = viewers.communicate(timeout=a.seconds + 120)
    except subprocess.TimeoutExpired:
        viewers.kill()
        out = "{}"
    mid_metrics = server.metrics()
    decoded = []
    for d in decoders:
        try:
            text, _ = d.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            d.kill()
            text = ""
        m = re.search(r"latency mocap->decoded: p50 ([\d.]+) ms, p99 ([\d.]+) ms \((\d+)", text)
        f = re.search(r"frames (\d+) \(([\d.]+) fps\), decoded (\d+), gaps (\d+)", text)
        decoded.append({"p50_ms": float(m.group(1)) if m else None,
                        "p99_ms": float(m.group(2)) if m else None,
                        "fps": float(f.group(2)) if f else None,
                        "gaps": int(f.group(4)) if f else None})
    sampler.stop()
    alive = server.alive()
    health = server.http("/healthz")[0]
    rc = server.stop()
    try:
        result = json.loads(out.strip().splitlines()[-1])
    except (ValueError, IndexError):
        result = {}
    m = mid_metrics
    summary = {
        "config": {"viewers": a.viewers, "phones": a.phones, "seconds": a.seconds, "fps": a.fps,
                   "size": a.size, "bitrate_kbps": a.bitrate, "slow": a.slow, "drop": a.drop},
        "viewers": result,
        "decoding_clients": decoded,
        "server": sampler.summary(),
        "metrics": {
            "frames_encoded": common.metric_sum(m, "splatcast_frames_encoded_total"),
            "video_frames_sent": common.metric_sum(m, "splatcast_video_frames_sent_total"),
            "video_frames_dropped": common.metric_sum(m, "splatcast_video_frames_dropped_total"),
            "clients_dropped": common.metric_sum(m, "splatcast_clients_dropped_total"),
            "ingest_frames": common.metric_sum(m, "splatcast_ingest_frames_total"),
            "ingest_errors": common.metric_sum(m, "splatcast_ingest_errors_total"),
            "clients_at_end": common.metric_sum(m, "splatcast_clients"),
        },
        "server_alive_at_end": alive, "healthz": health, "exit_code": rc,
    }
    reader = result.get("reader", {})
    ok = (alive and rc == 0 and reader.get("viewers") == a.viewers and
          (reader.get("delivery_min") or 0) >= a.min_delivery)
    summary["pass"] = bool(ok)
    common.write_json(a.out, summary)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
