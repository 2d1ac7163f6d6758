"""synhand across two "machines" over Zenoh: two sets of processes that share no iceoryx2
service (other service prefixes), one running `synhand send`, the other the node and
`sim-hand`, linked only by two `synhand bridge zenoh` processes over loopback TCP (multicast
scouting off: nothing leaves the machine). The Zenoh Python client (`eclipse-zenoh`, PyPI)
reads a command off the wire and sends bad inputs.

Run: ``SYNHAND_BIN=target/debug/synhand pytest apps/bridge/tests``.
"""

import csv
import json
import math
import os
import signal
import socket
import struct
import subprocess
import time
from pathlib import Path

import zenoh

ROOT = Path(__file__).resolve().parents[3]
BIN = str(Path(os.environ.get("SYNHAND_BIN", ROOT / "target/debug/synhand")).resolve())
CAPACITY = 64


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening(port):
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
        return True
    except OSError:
        return False


def status(cfg):
    r = subprocess.run([BIN, "status", str(cfg), "--json"], capture_output=True, text=True)
    return json.loads(r.stdout) if r.returncode == 0 else None


def wait_for(pred, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        v = pred()
        if v:
            return v
        time.sleep(0.1)
    return None


def decode_values(b, offset):
    n = struct.unpack_from("<I", b, offset)[0]
    return list(struct.unpack_from(f"<{n}d", b, offset + 8))


def input_bytes(hand, layout, kind, seq, values):
    header = struct.pack("<4Q", hand, layout, seq, 0)
    data = list(values) + [0.0] * (CAPACITY - len(values))
    return header + struct.pack("<II", kind, 0) + struct.pack("<II", len(values), 0) + struct.pack(f"<{CAPACITY}d", *data)


def test_two_machines_over_zenoh(tmp_path):
    port = free_port()
    pid = os.getpid()
    demo = (ROOT / "apps/synhand/configs/demo.toml").read_text()
    cfg = {}
    for side in ["a", "b"]:
        cfg[side] = tmp_path / f"{side}.toml"
        cfg[side].write_text(demo + f'\n[runtime]\nprefix = "zen{side}-{pid}"\nwait = "blocking"\n')
    rows = [[1.1 * k / 300, 0.3 * k / 300] for k in range(1, 301)]
    with open(tmp_path / "in.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["z1", "z2"])
        w.writerows(rows)
    subprocess.run([BIN, "map", str(cfg["a"]), "--input", str(tmp_path / "in.csv"), "-o",
                    str(tmp_path / "offline.csv")], check=True, capture_output=True)
    with open(tmp_path / "offline.csv") as f:
        want = [float(x) for x in list(csv.reader(f))[-1][2:]]

    def start(name, args, **kw):
        return subprocess.Popen([BIN, *args], stderr=open(tmp_path / f"{name}.log", "w"), **kw)

    procs = {}
    try:
        procs["node"] = start("node", ["run", str(cfg["a"]), "--quiet"])
        procs["sim"] = start("sim", ["sim-hand", str(cfg["a"])])
        procs["bridge_a"] = start("bridge_a", ["bridge", "zenoh", str(cfg["a"]), "--side", "node",
                                               "--listen", f"tcp/127.0.0.1:{port}", "--json",
                                               "--record", str(tmp_path / "a.mcap")],
                                  stdout=open(tmp_path / "bridge_a.json", "w"))
        procs["bridge_b"] = start("bridge_b", ["bridge", "zenoh", str(cfg["b"]), "--side", "remote",
                                               "--connect", f"tcp/127.0.0.1:{port}"])
        assert wait_for(lambda: listening(port), 20), (tmp_path / "bridge_a.log").read_text()
        zc = zenoh.Config()
        zc.insert_json5("mode", '"client"')
        zc.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        zc.insert_json5("scouting/multicast/enabled", "false")
        session = zenoh.open(zc)
        # the newest command only (a ring of one), however many pass
        commands = session.declare_subscriber("synhand/allegro/command", zenoh.handlers.RingChannel(1))
        schemas = session.declare_subscriber("synhand/allegro/schema")

        send = subprocess.run([BIN, "send", str(cfg["b"]), "--csv", str(tmp_path / "in.csv"),
                               "--rate", "500", "--wait", "20"], capture_output=True, text=True,
                              timeout=60)
        assert send.returncode == 0, (send.stderr, (tmp_path / "bridge_b.log").read_text())
        # the hand (on "machine" a) followed the sender (on "machine" b)
        st = wait_for(lambda: (s := status(cfg["a"])) and s["state"]
                      and max(abs(x - y) for x, y in zip(s["state"]["position"], want)) < 1e-3 and s, 10)
        assert st, status(cfg["a"])
        assert st["command"] == want
        assert st["status"]["inputs_accepted"] == len(rows)
        # machine b sees the node's command and status through the bridges
        sb = wait_for(lambda: (s := status(cfg["b"])) and s["command"] == want and s, 5)
        assert sb and sb["status"]["inputs_accepted"] == len(rows), status(cfg["b"])

        # the Zenoh Python client reads a command off the wire: the node's, exactly
        time.sleep(0.2)
        last = commands.try_recv()
        assert last is not None
        b = bytes(last.payload.to_bytes())
        assert len(b) == 32 + 16 + 8 + 8 + 8 * CAPACITY
        assert decode_values(b, 56) == want
        assert "layout=" in bytes(last.attachment.to_bytes()).decode()

        # bad inputs from another Zenoh peer are refused by the bridge, and the node keeps its command
        schema = bytes(schemas.recv().payload.to_bytes())
        hand, = struct.unpack_from("<Q", schema, 0)
        kind, n_inputs, _, _, input_layout = struct.unpack_from("<IIIIQ", schema, 128)
        att = f"hand=allegro;layout={input_layout:016x};len={n_inputs};kind=synergy-coordinates"
        inputs = session.declare_publisher("synhand/allegro/input")
        inputs.put(b"\x00" * 10, attachment=att)
        inputs.put(input_bytes(hand, input_layout, kind, 10**6, [math.nan, 0.1]), attachment=att)
        inputs.put(input_bytes(hand, input_layout, kind, 10**6 + 1, [0.1]), attachment=att)
        # a remote process with another layout (three inputs): refused, both layouts named
        other = 0x0123456789ABCDEF
        inputs.put(input_bytes(hand, other, kind, 1, [0.1, 0.2, 0.3]),
                   attachment=f"hand=allegro;layout={other:016x};len=3;kind=synergy-coordinates")
        time.sleep(1.5)
        assert status(cfg["a"])["command"] == want

        # a bridge that dies leaves the node without input: it goes stale as configured
        sine = start("sine", ["send", str(cfg["b"]), "--sine", "0.3,1", "--rate", "500",
                              "--duration", "60", "--wait", "20"])
        assert wait_for(lambda: (s := status(cfg["a"])) and s["status"]["mode"] == "running", 10)
        procs["bridge_b"].kill()
        assert wait_for(lambda: (s := status(cfg["a"])) and s["status"]["mode"] == "stale-hold", 5), status(cfg["a"])
        sine.kill()
        session.close()
    finally:
        for name in ["bridge_b", "bridge_a", "sim", "node"]:
            p = procs.get(name)
            if p and p.poll() is None:
                p.send_signal(signal.SIGINT)
                p.wait(timeout=15)
    counters = json.loads((tmp_path / "bridge_a.json").read_text())
    # the node side's bridge recorded its local services meanwhile, losing nothing
    from mcap.reader import make_reader
    with open(tmp_path / "a.mcap", "rb") as f:
        reader = make_reader(f)
        n_inputs = sum(1 for _, ch, _ in reader.iter_messages() if ch.topic.endswith("/input"))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}["synhand"]
    assert n_inputs == counters["imported"]["input"], (n_inputs, counters)
    assert all(v == "0" for k, v in meta.items() if k.startswith("missed.")), str(sorted(meta.items()))
    assert counters["imported"]["input"] >= len(rows)
    assert (counters["rejected_malformed"], counters["rejected_not_finite"], counters["rejected_length"]) == (1, 1, 1), counters
    assert counters["rejected_layout"] == 1, counters
    log = (tmp_path / "bridge_a.log").read_text()
    assert f"layout={other:016x}" in log and f"synhand.layout={input_layout:016x}" in log, log
