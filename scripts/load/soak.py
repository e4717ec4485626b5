#!/usr/bin/python3
"""Soak: splatcastd with phones and viewers for a long time (default one hour), sampling every
--interval seconds: server RSS and CPU, frames sent, clients, and the latency p50/p99 of the
last interval (from the bucket deltas of splatcast_mocap_to_send_seconds: mocap packet
arrival -> chunk handed to the transport). Writes the samples to --csv and prints a summary
with the memory growth: mean RSS of the last tenth of the run against the first tenth after
warm-up. Stops by itself.

The first avatar is a Gaussian avatar (`--gaussians`, made by `splatcast synth`), so the mapper,
FLAME, binding and the CPU rasterizer run for the whole soak too; the others are test patterns.
Every `--record-every` seconds a recording of it is started and stopped half a period later;
at the end every recording must parse with no torn row.

  scripts/load/soak.py --seconds 3600 --viewers 50 --csv soak.csv
"""
import argparse
import glob
import os
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402


def histogram(metrics, name):
    """{le: cumulative count} summed over all series of a histogram."""
    out = {}
    for key, v in metrics.items():
        if not key.startswith(name + "_bucket{"):
            continue
        le = key.split('le="', 1)[1].split('"', 1)[0]
        le = float("inf") if le == "+Inf" else float(le)
        out[le] = out.get(le, 0) + v
    return out


def quantile(delta, q):
    """Upper bound of the bucket holding quantile q of a cumulative-bucket delta."""
    if not delta:
        return None
    total = delta.get(float("inf"), max(delta.values()))
    if total <= 0:
        return None
    for le in sorted(delta):
        if delta[le] >= q * total:
            return le
    return float("inf")


def gaussian_avatar(workdir, gaussians):
    """(model.npz, avatar folder) of a procedural head with `gaussians` Gaussians."""
    model, avatar = os.path.join(workdir, "model.npz"), os.path.join(workdir, "avatar")
    tool = common.binary("splatcast")
    subprocess.run([tool, "-q", "synth", "model", "--out", model], check=True, stdout=subprocess.DEVNULL)
    subprocess.run([tool, "-q", "synth", "avatar", "--model", model, "--out", avatar, "--gaussians",
                    str(gaussians)], check=True, stdout=subprocess.DEVNULL)
    return model, avatar


def control(server, field, avatar=b"a0"):
    """One control message (8 = StartRecording, 9 = StopRecording) on its own connection: an
    idle raw socket that never answers pings would be closed by the server long before."""
    sock, rest = common.ws_connect(server.port)
    sock.sendall(common.ws_frame(2, common.join_room("load", name="soak-recorder")))
    sock.sendall(common.ws_frame(2, common.pb_len(field, common.pb_len(1, avatar))))
    frames = common.ws_read_frames(sock, rest, timeout=1.0)
    sock.close()
    return any(8 in common.server_fields(p) for op, p in frames if op == 2)  # RecordingStatus


def record_periodically(server, period, stop, log):
    """Start a recording of a0, stop it period/2 later, every `period` seconds, until `stop`."""
    while not stop.wait(period / 2):
        try:
            started = control(server, 8)
            stop.wait(period / 2)
            stopped = control(server, 9)
            if started and stopped:
                log["cycles"] += 1
            else:
                log["errors"].append(f"no RecordingStatus (start {started}, stop {stopped})")
        except OSError as e:
            log["errors"].append(str(e))


def check_recordings(folder):
    """Counts of recordings, rows and files that are torn or fail `splatcast replay`'s parser."""
    files = sorted(glob.glob(os.path.join(folder, "*.csv")))
    rows = torn = unreadable = 0
    for f in files:
        with open(f, newline="") as fh:
            text = fh.read()
        torn += not text.endswith("\n")
        rows += max(0, text.count("\n") - 1)
        port = common.free_port(common.socket.SOCK_DGRAM)
        p = subprocess.run([common.binary("splatcast"), "replay", f, "--to", f"127.0.0.1:{port}",
                            "--as", "livelink", "--frames", "1", "--rate", "1000"],
                           capture_output=True, timeout=60)
        unreadable += p.returncode != 0
    return {"files": len(files), "rows": rows, "torn": torn, "unreadable": unreadable}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=3600)
    ap.add_argument("--interval", type=float, default=10)
    ap.add_argument("--warmup", type=float, default=60, help="not counted in the growth figure")
    ap.add_argument("--viewers", type=int, default=50)
    ap.add_argument("--phones", type=int, default=4)
    ap.add_argument("--fps", type=int, default=30)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--gaussians", type=int, default=20000,
                    help="Gaussians of the first avatar (0: test patterns only)")
    ap.add_argument("--record-every", type=float, default=300, help="seconds; 0 = never")
    ap.add_argument("--csv", default="soak.csv")
    ap.add_argument("--out", help="JSON summary")
    a = ap.parse_args()
    if a.seconds > 4 * 3600:
        sys.exit("--seconds: at most 4 hours")

    yaml, phones = common.load_config(avatars=a.phones, fps=a.fps, size=a.size)
    server = common.Server(yaml)
    if a.gaussians > 0:
        model, avatar = gaussian_avatar(server.dir, a.gaussians)
        synthetic = "      - id: a0\n        source: synthetic\n"
        assert synthetic in yaml
        yaml = yaml.replace(synthetic, "      - id: a0\n        source: avatar\n"
                            f"        avatar_dir: {avatar}\n        model: {model}\n")
        server = common.Server(yaml, workdir=server.dir)
    server.start()
    stop_recording, rec_log = threading.Event(), {"cycles": 0, "errors": []}
    if a.record_every > 0:
        threading.Thread(target=record_periodically, daemon=True,
                         args=(server, a.record_every, stop_recording, rec_log)).start()
    for proto, port in phones:
        common.replay(common.PHONE_RECORDING, proto, port, seconds=a.seconds + 30)
    viewers = common.spawn(["node", os.path.join(common.ROOT, "scripts", "load", "viewers.mjs"),
                            "--port", str(server.port), "--room", "load", "--viewers", str(a.viewers),
                            "--seconds", str(a.seconds)], stdout=subprocess.PIPE, text=True)
    state = {"hist": histogram(server.metrics(), "splatcast_mocap_to_send_seconds"), "sent": 0.0}

    def extra():
        m = server.metrics()
        h = histogram(m, "splatcast_mocap_to_send_seconds")
        delta = {le: h.get(le, 0) - state["hist"].get(le, 0) for le in h}
        state["hist"] = h
        sent = common.metric_sum(m, "splatcast_video_frames_sent_total")
        d_sent, state["sent"] = sent - state["sent"], sent
        p50, p99 = quantile(delta, 0.5), quantile(delta, 0.99)
        return {"latency_p50_ms": "" if p50 is None else round(p50 * 1000, 1),
                "latency_p99_ms": "" if p99 is None else round(p99 * 1000, 1),
                "frames_sent": int(d_sent),
                "clients": int(common.metric_sum(m, "splatcast_clients")),
                "clients_dropped_total": int(common.metric_sum(m, "splatcast_clients_dropped_total"))}

    sampler = common.Sampler(server.proc.pid, a.interval, a.csv, extra)
    sampler.start()
    try:
        out, _ = viewers.communicate(timeout=a.seconds + 120)
    except subprocess.TimeoutExpired:
        viewers.kill()
        out = ""
    sampler.stop()
    stop_recording.set()
    alive = server.alive()
    rc = server.stop()
    recordings = check_recordings(os.path.join(server.dir, "recordings"))
    recordings.update(rec_log)
    s = [x for x in sampler.samples if x[0] >= a.warmup]
    n = max(1, len(s) // 10)
    first = sum(x[2] for x in s[:n]) / n if s else 0
    last = sum(x[2] for x in s[-n:]) / n if s else 0
    p99s = [x[3]["latency_p99_ms"] for x in s if x[3].get("latency_p99_ms") not in ("", None)]
    import json
    try:
        view = json.loads(out.strip().splitlines()[-1])
    except (ValueError, IndexError):
        view = {}
    summary = {"seconds": a.seconds, "viewers": a.viewers, "phones": a.phones,
               "rss_mb_first_tenth": round(first, 1), "rss_mb_last_tenth": round(last, 1),
               "rss_growth_percent": round(100 * (last - first) / first, 2) if first else None,
               "latency_p99_ms_first_tenth": p99s[:max(1, len(p99s) // 10)],
               "latency_p99_ms_last_tenth": p99s[-max(1, len(p99s) // 10):],
               "latency_p99_ms_max_interval": max(p99s) if p99s else None,
               "server": sampler.summary(), "viewers_summary": view.get("reader", {}),
               "gaussians": a.gaussians, "recordings": recordings,
               "server_alive": alive, "exit_code": rc, "csv": a.csv}
    summary["pass"] = bool(alive and rc == 0 and summary["rss_growth_percent"] is not None and
                           summary["rss_growth_percent"] < 5 and not recordings["torn"] and
                           not recordings["unreadable"] and not rec_log["errors"])
    common.write_json(a.out, summary)
    return 0 if summary["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
