"""ROS 2 wire compatibility of `synhand ros2`, against an independent DDS implementation.

A node (`synhand run`) and the bridge (`synhand ros2`) run beside a Cyclone DDS peer
(``cyclone_peer.py``, Cyclone's Python binding from PyPI, with ROS 2's type and topic names),
all inside a network namespace this test makes (``unshare -n``): DDS discovers by multicast, so
the namespace has only its loopback and a veth pair of its own, and nothing leaves it. RustDDS
skips loopback interfaces, hence the veth pair.

The peer's ``Float64MultiArray`` inputs move the commands it receives as ``JointState``; every
command equals one of the offline pipeline's (``synhand map``) for the same inputs, the last one
the last; the three bad inputs are refused and counted; the peer's ``/joint_states`` reach the
hand's state service.

Run: ``SYNHAND_BIN=target/debug/synhand pytest apps/ros2/tests`` (as root: ``unshare -n``).
"""

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
BIN = str(Path(os.environ.get("SYNHAND_BIN", ROOT / "target/debug/synhand")).resolve())
PEER = Path(__file__).with_name("cyclone_peer.py")

NETNS = """
set -eu
ip link set lo up
ip link add synhand0 type veth peer name synhand1
ip addr add 10.213.0.1/24 dev synhand0
ip link set synhand0 up multicast on
ip link set synhand1 up
ip route add 224.0.0.0/4 dev synhand0
export CYCLONEDDS_URI='<General><Interfaces><NetworkInterface name="synhand0" multicast="true"/></Interfaces></General>'
"{bin}" run cfg.toml --quiet 2> node.log & N=$!
"{bin}" ros2 cfg.toml --json > bridge.json 2> bridge.log & R=$!
set +e
timeout 90 "{python}" "{peer}" allegro inputs.csv peer.json > peer.log 2>&1
echo $? > peer.rc
"{bin}" status cfg.toml --json > status.json 2> status.log
kill -INT $R $N
wait
"""


def test_ros2_bridge_against_cyclone_dds(tmp_path):
    assert shutil.which("unshare") and shutil.which("ip"), "needs util-linux unshare and iproute2"
    cfg = (ROOT / "apps/synhand/configs/demo.toml").read_text()
    (tmp_path / "cfg.toml").write_text(
        cfg + f'\n[runtime]\nprefix = "ros2-{os.getpid()}"\nwait = "blocking"\n'
    )
    rows = [[1.1 * k / 100, 0.3 * k / 100] for k in range(1, 101)]
    with open(tmp_path / "inputs.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["z1", "z2"])
        w.writerows(rows)
    script = NETNS.format(bin=BIN, python=sys.executable, peer=PEER)
    r = subprocess.run(["unshare", "-n", "bash", "-c", script], cwd=tmp_path,
                       capture_output=True, text=True, timeout=180)
    logs = {n: (tmp_path / n).read_text() if (tmp_path / n).exists() else ""
            for n in ["peer.log", "bridge.log", "node.log", "status.log"]}
    assert r.returncode == 0, (r.stderr, logs)
    assert (tmp_path / "peer.rc").read_text().strip() == "0", logs

    subprocess.run([BIN, "map", "cfg.toml", "--input", "inputs.csv", "-o", "offline.csv"],
                   cwd=tmp_path, check=True, capture_output=True)
    with open(tmp_path / "offline.csv") as f:
        offline = [[float(x) for x in row[2:]] for row in list(csv.reader(f))[1:]]
    peer = json.loads((tmp_path / "peer.json").read_text())
    got = peer["commands"]
    assert got[-1] == offline[-1], (got[-1], offline[-1])
    waiting = got[0]  # the node's initial command, before any input
    strays = [c for c in got if c != waiting and c not in offline]
    assert not strays, strays[:3]
    assert len(peer["actuators"]) == len(offline[0])

    bridge = peer["status"]["bridge"]
    assert bridge["inputs_forwarded"] == len(rows), bridge
    assert (bridge["rejected_not_finite"], bridge["rejected_length"], bridge["rejected_foreign"]) == (1, 1, 1), bridge
    assert bridge["rejected_malformed"] == 1, bridge
    assert peer["status"]["node"]["inputs_accepted"] == len(rows), peer["status"]
    final = json.loads((tmp_path / "bridge.json").read_text())
    assert final["joint_states_forwarded"] == 5, final

    # the peer's /joint_states reached the hand's state service, mapped by name
    status = json.loads((tmp_path / "status.json").read_text())
    state = status["state"]["position"]
    assert state == peer["state_sent"], (state, peer["state_sent"])
