#!/usr/bin/python3
"""Writes the seed corpora in fuzz/corpus/<target>/ (run once; the output is committed).

Seeds are small valid inputs of each format, written here independently of the C++ code
(OSC by hand after the OSC 1.0 spec, PLY/OBJ/CSV/YAML as text, NPZ/NPY with numpy, pickles
with Python's pickle, client messages with protoc --encode), plus the captured packets in
tests/data/osc/. The fuzzer grows its own corpus from these in the build folder.
Usage: /usr/bin/python3 fuzz/make_seeds.py   (needs numpy and protoc)
"""
import io
import os
import pickle
import struct
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "fuzz", "corpus")
sys.path.insert(0, ROOT)


def write(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def pad(b):
    return b + b"\0" * (4 - len(b) % 4)


def osc_string(s):
    return pad(s.encode())


def osc_message(address, *args):
    tags, payload = ",", b""
    for a in args:
        if isinstance(a, bool):
            tags += "T" if a else "F"
        elif isinstance(a, int):
            tags += "i"
            payload += struct.pack(">i", a)
        elif isinstance(a, float):
            tags += "f"
            payload += struct.pack(">f", a)
        elif isinstance(a, str):
            tags += "s"
            payload += osc_string(a)
        elif isinstance(a, bytes):
            tags += "b"
            payload += struct.pack(">i", len(a)) + a + b"\0" * ((4 - len(a) % 4) % 4)
    return osc_string(address) + osc_string(tags) + payload


def osc_bundle(timetag, *elements):
    out = osc_string("#bundle") + struct.pack(">Q", timetag)
    for e in elements:
        out += struct.pack(">i", len(e)) + e
    return out


def framed(datagrams, step_ms=1):
    """fuzz_util.h framing: [u16 length][u8 clock step or flags][bytes]."""
    return b"".join(struct.pack(">HB", len(d), step_ms) + d for d in datagrams)


def captures(prefix):
    d = os.path.join(ROOT, "tests", "data", "osc")
    return [(n, open(os.path.join(d, n), "rb").read())
            for n in sorted(os.listdir(d)) if n.startswith(prefix) and n.endswith(".bin")]


# ---- OSC packets.
for name, data in captures("facecap") + captures("vmc") + captures("hostile"):
    write("osc_packet", name, data)
write("osc_packet", "all_types.bin",
      osc_message("/t", 1, 2.5, "s", b"\x01\x02\x03", True, False))
write("osc_packet", "nested.bin",
      osc_bundle(1, osc_bundle(2, osc_message("/W", 3, 0.5)), osc_message("/HR", 1.0, 2.0, 3.0)))

# ---- Face Cap: a whole frame (pose then /W 0..51), one datagram per message and as a bundle.
facecap = [osc_message("/HT", 1.0, -2.0, 30.0), osc_message("/HR", 5.0, -10.0, 2.0),
           osc_message("/ELR", 3.0, 4.0), osc_message("/ERR", 3.0, 4.0)]
facecap += [osc_message("/W", i, (i % 10) / 10.0) for i in range(52)]
write("facecap", "frame_messages.bin", framed(facecap))
write("facecap", "frame_bundle.bin", framed([osc_bundle(1, *facecap)]))
write("facecap", "hrq_partial.bin",
      framed([osc_message("/HRQ", 0.0, 0.0, 0.0, 1.0), osc_message("/W", 24, 0.75)], 20))
for name, data in captures("facecap"):
    write("facecap", name, framed([data]))

# ---- VMC: blend values, bones, Apply, in a split bundle.
vmc = [osc_message("/VMC/Ext/Blend/Val", n, 0.5) for n in ("JawOpen", "EyeBlinkLeft", "jawOpen")]
vmc += [osc_message("/VMC/Ext/Bone/Pos", bone, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 1.0)
        for bone in ("Head", "LeftEye", "RightEye", "Hips")]
vmc += [osc_message("/VMC/Ext/OK", 1), osc_message("/VMC/Ext/T", 12.5)]
write("vmc", "frame.bin", framed([osc_bundle(1, *vmc[:4]), osc_bundle(1, *vmc[4:],
                                  osc_message("/VMC/Ext/Blend/Apply"))]))
write("vmc", "bones_only.bin", framed([osc_bundle(1, *vmc[3:6])], 200))
for name, data in captures("vmc"):
    write("vmc", name, framed([data]))

# ---- Live Link Face and iFacialMocap captures.
for name, data in captures("llf"):
    write("livelink", name, data)
for name, data in captures("ifacialmocap"):
    write("ifacialmocap", name, data)
write("ifacialmocap", "short.txt", "jawOpen-50|eyeBlink_L-100|=head#1.5,-2,3,0.1,0.2,0.3|"
      "rightEye#1,2,3|leftEye#4,5,6|")

# ---- Client messages (protoc --encode), framed as one session's messages (flags 1 = binary).
proto_dir = os.path.join(ROOT, "proto")


def client(text):
    return subprocess.run(["protoc", "-I", proto_dir, "--encode=splatcast.v1.ClientMessage",
                           "splatcast/v1/client.proto"], input=text.encode(), check=True,
                          capture_output=True).stdout


join = client('request_id: 1 join_room { room: "open" name: "fuzz" }')
write("client_message", "join_subscribe.bin", framed([
    join, client('request_id: 2 subscribe { stream_id: 1 }'),
    client('request_id: 3 set_camera { avatar_id: "a1" camera { yaw_deg: 30 pitch_deg: 10 '
           'distance: 0.6 fov_deg: 20 } }'),
    client('request_id: 4 request_keyframe { stream_id: 1 }'),
    client('request_id: 5 unsubscribe { stream_id: 1 }'), client('leave_room {}')], 1))
write("client_message", "blendshapes.bin", framed([
    join, client('set_blendshapes { avatar_id: "a2" override: true weights { weights { key: '
                 '"jawOpen" value: 0.5 } weights { key: "eyeBlink_L" value: 1 } head_rotation: 0.1 '
                 'head_rotation: 0.2 head_rotation: 0.3 } }'),
    client('set_blendshapes { avatar_id: "a2" override: false }')], 1))
write("client_message", "locked.bin", framed([
    client('join_room { room: "locked" token: "s3cret-room-token" auto_subscribe: CODEC_JPEG }'),
    client('start_recording { avatar_id: "b1" }'), client('stop_recording {}'),
    client('start_replay { avatar_id: "b1" recording: "x.csv" loop: true }'),
    client('stop_replay { avatar_id: "b1" }'), client('ping { client_time_us: 123 }'),
    client('ack { stream_id: 1 frame_id: 9 decode_us: 100 }')], 1))
write("client_message", "bad.bin", framed([
    client('join_room { room: "nope" }'), client('join_room { room: "locked" token: "x" }'),
    b"\xff\xff\xff", b"text frame"], 1) + framed([b"text"], 0))
try:
    write("client_message", "bind_source.bin", framed([join, client(
        'bind_source { listener: "facecap" sender: "127.0.0.1" avatar_id: "a1" }')], 1))
except subprocess.CalledProcessError:
    pass  # older proto without BindSource

# ---- Config YAML.
doc = open(os.path.join(ROOT, "docs", "configuration.md")).read()
example = doc.split("```yaml\n", 1)[1].split("```", 1)[0]
write("config", "docs_example.yaml", example)
write("config", "small.yaml", "server:\n  port: 0\nrender: {fps: 60, width: 64, height: 64}\n"
      "rooms:\n  - id: r\n    avatars: [{id: a}]\nrender.fps=30\nserver.port=9\n")
write("config", "anchors.yaml", "base: &b {id: x}\nrooms:\n  - *b\n  - {<<: *b, token: t}\n")

# ---- PLY: ascii mesh, binary 3DGS (degree 1), big-endian list.
write("ply", "ascii.ply", "ply\nformat ascii 1.0\ncomment c\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
names = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"]
names += [f"f_rest_{i}" for i in range(9)] + ["opacity", "scale_0", "scale_1", "scale_2",
                                              "rot_0", "rot_1", "rot_2", "rot_3"]
header = "ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
header += "".join(f"property float {n}\n" for n in names) + "end_header\n"
body = np.random.default_rng(1).standard_normal((4, len(names))).astype("<f4").tobytes()
write("ply", "gaussians.ply", header.encode() + body)
header = ("ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\nproperty "
          "double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_indices\n"
          "end_header\n")
write("ply", "big_endian.ply", header.encode() + np.arange(6, dtype=">f8").tobytes() +
      b"\x03" + np.array([0, 1, 1], ">u4").tobytes())

# ---- NPZ / NPY with numpy.
def npz(compressed, **arrays):
    b = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(b, **arrays)
    return b.getvalue()


arrays = dict(a=np.arange(6, dtype="<f4").reshape(2, 3), b=np.array([1, 2], "<i8"),
              c=np.asfortranarray(np.ones((2, 2), "<f8")), d=np.array(3.0), e=np.zeros(0, "u1"),
              f=np.array([True, False]))
write("npz", "stored.npz", npz(False, **arrays))
write("npz", "deflated.npz", npz(True, **arrays))
for name, arr in arrays.items():
    b = io.BytesIO()
    np.save(b, arr)
    write("npz", f"{name}.npy", b.getvalue())

# ---- Pickles, protocols 0..4: dicts of numpy arrays, strings, nested lists (FLAME-like keys).
flame_like = {"v_template": np.zeros((4, 3)), "f": np.array([[0, 1, 2]], dtype=np.uint32),
              "shapedirs": np.ones((4, 3, 2), np.float32), "bs_style": "lbs",
              "kintree_table": np.array([[-1, 0], [0, 1]], np.int64), "J": [[0.0, 1.0, 2.0]],
              "nested": {"x": (1, 2.5, None, True)}}
for proto in range(5):
    write("pkl", f"flame_like_p{proto}.pkl", pickle.dumps(flame_like, protocol=proto))
write("pkl", "latin1.pkl", pickle.dumps({"s": "\u00e9", "b": b"\x00\x01"}, protocol=2))

# ---- OBJ.
write("obj", "tri.obj", "# c\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
      "f 1/1 2/2 3/3\nf 2 4 3\n")
write("obj", "quad_negative.obj", "o q\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\n"
      "f -4//1 -3//1 -2//1 -1//1\ns off\n")

# ---- Recording CSV (header as dataset::RecordingHeader writes it) and the other sequences.
pose = ["timestamp_s", "receive_time_us", "sequence", "head_pitch", "head_yaw", "head_roll",
        "head_tx", "head_ty", "head_tz", "left_eye_pitch", "left_eye_yaw", "right_eye_pitch",
        "right_eye_yaw"]
src = open(os.path.join(ROOT, "src", "arkit", "blendshapes.cpp")).read()
names_block = src.split("kNames = {", 1)[1].split("};", 1)[0]
arkit = [t.strip().strip('"') for t in names_block.replace("\n", " ").split(",") if t.strip()]
assert len(arkit) == 52, len(arkit)
rows = [",".join(pose + arkit)]
for i in range(3):
    rows.append(",".join([f"{i / 60:.6f}", str(1000 + i), str(i + 1)] + ["0.1"] * 10 +
                         [f"{(j + i) % 10 / 10:.2f}" for j in range(52)]))
write("recording_csv", "recording.csv", "\n".join(rows) + "\n")
write("recording_csv", "recording_crlf_blank.csv", "\r\n".join(rows[:2]) + "\r\n\r\n")
for name in ("llf_small.csv", "facecap_small.txt"):
    write("recording_csv", name, open(os.path.join(ROOT, "tests", "data", "dataset", name),
                                      "rb").read())
print("seeds written to", OUT)
