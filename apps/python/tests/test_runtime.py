"""The runtime from Python: inputs sent to a real `synhand run` node over iceoryx2, its commands
and the simulated hand's states read back, and the node's defences counted."""

import os
import subprocess
import time

import numpy as np
import pytest

import synhand


@pytest.fixture
def node(tmp_path, root, synhand_cli):
    tag = f"py{os.getpid()}"
    demo = (root / "apps/synhand/configs/demo.toml").read_text()
    cfg_path = tmp_path / "node.toml"
    cfg_path.write_text(
        demo
        + f'\n[runtime]\nhand_id = "{tag}"\nprefix = "synhand-{tag}"\nwait = "blocking"\n'
        + "input_timeout_s = 5.0\n\n[sim]\ntime_constant_s = 0.01\nmax_velocity = 20.0\n"
    )
    procs = []
    for cmd in ("run", "sim-hand"):
        log = open(tmp_path / f"{cmd}.log", "w")
        procs.append(subprocess.Popen([synhand_cli, cmd, str(cfg_path)], stdout=subprocess.DEVNULL,
                                      stderr=log, cwd=tmp_path))
    yield synhand.Config.load(cfg_path)
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


def test_send_and_monitor_a_node(node):
    sender = synhand.Sender(node, wait=20.0)
    assert len(sender) == 2 and sender.input_names == ["z1", "z2"]
    monitor = synhand.Monitor(node)
    offline = synhand.Pipeline(node)
    rng = np.random.default_rng(3)
    for u in rng.normal(scale=0.4, size=(20, 2)):
        seq = sender.send(u)
        c = monitor.wait_command(timeout=5.0, seq=seq)
        assert c is not None, "no command for the input"
        assert c["input_seq"] == seq and c["mode"] == "running"
        # the node's command is the offline pipeline's, bit for bit (joint to joint is stateless)
        assert np.array_equal(c["values"], offline.step(u))
    last = c["values"]

    # the node refuses what the sender's check would have refused, counts it, keeps its command
    bad = sender.send([np.nan, 0.0], check=False)
    wrong = sender.send([0.1, 0.2, 0.3], check=False)
    deadline = time.time() + 5
    status = None
    while time.time() < deadline:
        monitor.poll()
        status = monitor.status
        if status and status["rejected_not_finite"] >= 1 and status["rejected_length"] >= 1:
            break
        time.sleep(0.02)
    assert status and status["rejected_not_finite"] == 1 and status["rejected_length"] == 1, status
    assert wrong == bad + 1
    monitor.poll()
    assert np.array_equal(monitor.command["values"], last)
    with pytest.raises(synhand.StepError, match="not finite"):
        sender.send([np.nan, 0.0])
    with pytest.raises(synhand.StepError, match="length 1, the node takes 2"):
        sender.send([0.0])

    # the simulated hand follows the commands and publishes its state
    deadline = time.time() + 5
    while time.time() < deadline:
        monitor.poll()
        s = monitor.state
        if s is not None and np.allclose(s["position"], last, atol=1e-3):
            break
        time.sleep(0.02)
    assert s is not None and np.allclose(s["position"], last, atol=1e-3)
    assert s["joints"].shape == (len(offline.joint_names),)

    # synhand.send: rows at a rate, from a sender of its own
    rows = np.linspace([0.0, 0.0], [0.8, -0.4], 25)
    seq = synhand.send(node, rows, rate_hz=250.0)
    c = monitor.wait_command(timeout=5.0, seq=seq)
    assert c is not None and c["input_seq"] == seq
    assert np.array_equal(c["values"], offline.step(rows[-1]))


def test_no_node_is_a_clear_error(tmp_path):
    cfg = synhand.Config.parse(
        '[source]\nhand = "xu-prosthetic"\n[synergy]\nmethod = "pca"\ndataset = "xu2015"\n'
        '[mapping]\nmethod = "identity"\n[runtime]\nhand_id = "nobody-here"\nprefix = "synhand-none"\n',
        tmp_path / "none.toml",
    )
    t0 = time.time()
    with pytest.raises(synhand.NodeError, match="nobody-here|input"):
        synhand.Sender(cfg, wait=0.3)
    assert time.time() - t0 < 5
