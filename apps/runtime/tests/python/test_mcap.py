"""An MCAP recording of `synhand run --record`, read by the `mcap` Python reader (PyPI), an
implementation independent of the Rust writer: every message decodes as JSON against its
channel's JSON Schema encoding, and the counts equal the node's own counters.

Run: ``SYNHAND_BIN=target/debug/synhand pytest apps/runtime/tests/python``.
"""

import csv
import json
import os
import signal
import subprocess
import time
from pathlib import Path

from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[4]
BIN = str(Path(os.environ.get("SYNHAND_BIN", ROOT / "target/debug/synhand")).resolve())


def test_a_recording_reads_back_in_the_mcap_python_reader(tmp_path):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text((ROOT / "apps/synhand/configs/demo.toml").read_text()
                   + f'\n[runtime]\nprefix = "mcap-py-{os.getpid()}"\nwait = "blocking"\n')
    rows = [[0.9 * k / 200, -0.2 * k / 200] for k in range(1, 201)]
    with open(tmp_path / "in.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["z1", "z2"])
        w.writerows(rows)
        w.writerow(["nan", "0.1"])  # refused by the node, recorded all the same
    rec = tmp_path / "run.mcap"
    node = subprocess.Popen([BIN, "run", str(cfg), "--record", str(rec)],
                            stderr=open(tmp_path / "node.log", "w"))
    sim = subprocess.Popen([BIN, "sim-hand", str(cfg)], stderr=subprocess.DEVNULL)
    try:
        send = subprocess.run([BIN, "send", str(cfg), "--csv", str(tmp_path / "in.csv"),
                               "--rate", "500", "--wait", "30", "--unchecked"],
                              capture_output=True, text=True, timeout=60)
        assert send.returncode == 0, send.stderr
        time.sleep(0.5)
    finally:
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=10)
        node.send_signal(signal.SIGINT)
        node.wait(timeout=20)
    log = (tmp_path / "node.log").read_text()
    assert node.returncode == 0, log
    assert "none missed" in log, log

    counts, last_status, schemas = {}, None, {}
    postures, input_seqs = [], []
    with open(rec, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json"
            assert schema.encoding == "jsonschema"
            json.loads(schema.data)  # a JSON Schema document
            body = json.loads(message.data)
            assert body["header"]["seq"] == message.sequence
            kind = channel.topic.rsplit("/", 1)[1]
            counts[kind] = counts.get(kind, 0) + 1
            schemas[kind] = schema.name
            if kind == "status":
                last_status = body
            if kind == "posture":
                postures.append((body["header"]["seq"], body["input_seq"]))
            if kind == "input":
                input_seqs.append(body["header"]["seq"])
        meta = {m.name: m.metadata for m in reader.iter_metadata()}["synhand"]
    c = last_status["counters"]
    assert last_status["mode"] == "stopped"
    # every input the node counted, and each command and posture the node published
    assert counts["input"] == c["inputs_accepted"] + c["rejected_not_finite"] == len(rows) + 1
    assert c["rejected_not_finite"] == 1
    assert counts["command"] == c["steps"] + 2, (counts, c)  # activation and shutdown too
    # one posture at activation, then one per step on new input: the node steps on the newest
    # of the inputs that arrived since its last step (under load several arrive together), so
    # every posture the node published is recorded (its numbering 1..n without a gap), each
    # names an input the recording holds, in order, and the last accepted input was stepped on
    seqs = [p[0] for p in postures]
    assert seqs == list(range(1, len(postures) + 1)), seqs
    assert 1 < len(postures) <= c["inputs_accepted"] + 1, (counts, c)
    stepped = [p[1] for p in postures[1:]]
    assert stepped == sorted(set(stepped)) and set(stepped) <= set(input_seqs), stepped
    assert stepped[-1] == max(input_seqs) - 1, (stepped[-1], max(input_seqs))  # the NaN is last
    assert all(int(meta[f"missed.{k}"]) == 0 for k in counts), meta
    assert all(int(meta[f"messages.{k}"]) == n for k, n in counts.items()), meta
    assert schemas["command"] == "synhand.v1.command"
