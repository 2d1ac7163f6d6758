"""The pipeline from Python: the CLI's commands bit for bit, errors that leave it usable."""

import subprocess

import numpy as np
import pytest

import synhand


def test_run_equals_cli_map_bit_for_bit(tmp_path, root, synhand_cli):
    config = root / "apps/synhand/configs/demo.toml"
    rng = np.random.default_rng(7)
    # A synergy trajectory reaching past the limits, so that clamping is exercised too.
    u = np.cumsum(rng.normal(scale=0.05, size=(400, 2)), axis=0)
    inputs = tmp_path / "inputs.csv"
    with open(inputs, "w") as f:
        f.write("z1,z2\n")
        for row in u:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    out = tmp_path / "commands.csv"
    subprocess.run(
        [synhand_cli, "map", str(config), "--input", str(inputs), "-o", str(out)],
        check=True,
        cwd=tmp_path,
    )
    cli = np.loadtxt(out, delimiter=",", skiprows=1)[:, 2:]

    pipe = synhand.Pipeline(synhand.Config.load(config))
    py = pipe.run(u)
    assert py.shape == cli.shape == (400, len(pipe.actuator_names))
    assert np.array_equal(py.view(np.uint64), cli.view(np.uint64))

    # step by step gives the same bits as run
    pipe.reset()
    stepped = np.stack([pipe.step(row) for row in u])
    assert np.array_equal(stepped.view(np.uint64), py.view(np.uint64))
    # and the shipped copy of the config is the same config
    again = synhand.Pipeline(synhand.Config.shipped("demo")).run(u)
    assert np.array_equal(again, py)


def test_commands_within_limits():
    pipe = synhand.Pipeline(synhand.Config.shipped("demo"))
    u = np.linspace([-5.0, -5.0], [5.0, 5.0], 200)
    c = pipe.run(u)
    lim = pipe.limits
    assert np.all(c >= lim[:, 0]) and np.all(c <= lim[:, 1])
    pipe.reset()
    pipe.step(u[-1])
    assert pipe.clamped > 0


def test_bad_config_names_file_line_and_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[source]\nhand = "xu-prosthetic"\n\n[synergy]\nmethod = "pca"\ndataset = "xu2015"\n'
        'components = 200\n\n[target]\nhand = "allegro"\n\n[mapping]\nmethod = "identity"\n'
    )
    with pytest.raises(synhand.ConfigError) as e:
        synhand.Pipeline(synhand.Config.load(bad))
    msg = str(e.value)
    assert "bad.toml:7" in msg and "components" in msg
    with pytest.raises(synhand.ConfigError, match=r"bad2\.toml:2.*Did you mean `allegro`"):
        synhand.Pipeline(synhand.Config.parse(
            '[source]\nhand = "alegro"\n[synergy]\nmethod = "pca"\n[mapping]\nmethod = "identity"\n',
            tmp_path / "bad2.toml"))
    with pytest.raises(synhand.ConfigError, match="no shipped config"):
        synhand.Config.shipped("nope")


def test_bad_inputs_raise_and_the_pipeline_stays_usable():
    cfg = synhand.Config.shipped("demo")
    pipe = synhand.Pipeline(cfg)
    first = pipe.step([0.3, -0.2]).copy()
    with pytest.raises(synhand.StepError, match=r"z2.*not finite"):
        pipe.step([0.1, np.nan])
    with pytest.raises(synhand.StepError, match="length 3, expected 2"):
        pipe.step([0.1, 0.2, 0.3])
    with pytest.raises(synhand.StepError, match="row 1: .*not finite"):
        pipe.run(np.array([[0.1, 0.2], [np.inf, 0.0]]))
    with pytest.raises(synhand.StepError, match="3 columns, expected 2"):
        pipe.run(np.zeros((4, 3)))
    # after the refusals, it goes on as a fresh pipeline fed the accepted inputs would
    fresh = synhand.Pipeline(cfg)
    assert np.array_equal(fresh.step([0.3, -0.2]), first)
    fresh.step([0.1, 0.2])
    assert np.array_equal(pipe.step([0.4, 0.4]), fresh.step([0.4, 0.4]))


def test_step_into_out_and_names():
    pipe = synhand.Pipeline(synhand.Config.shipped("demo"))
    out = np.empty(len(pipe.actuator_names))
    r = pipe.step(np.array([0.2, 0.1]), out=out)
    assert r is out or np.shares_memory(r, out)
    assert pipe.input_names == ["z1", "z2"]
    assert pipe.joint_names[:2] == ["joint_0.0", "joint_1.0"]
    assert pipe.target_hand.name == "allegro_right"
    assert pipe.source_posture.shape == (pipe.source_hand.n_actuators,)
    assert pipe.input_kind == "synergy-coordinates"
    with pytest.raises(ValueError, match="out has length"):
        pipe.step([0.0, 0.0], out=np.empty(3))


def test_hand_kinematics_against_finite_differences():
    h = synhand.hand("allegro")
    lim = h.limits
    q = (lim[:, 0] + lim[:, 1]) / 2
    p = h.reference_positions(q)
    assert p.shape == (len(h.reference_point_names), 3)
    J = h.reference_jacobian(q)
    eps = 1e-6
    Jfd = np.stack(
        [((h.reference_positions(q + eps * e) - h.reference_positions(q - eps * e)) / (2 * eps)).ravel()
         for e in np.eye(h.n_actuators)],
        axis=1,
    )
    assert np.allclose(J, Jfd, atol=1e-7)
    T, Jl = h.link_kinematics(q, h.reference_points[0]["link"])
    assert T.shape == (4, 4) and Jl.shape == (6, h.n_actuators)
    assert np.allclose(T[3], [0, 0, 0, 1])
    c = h.couplings
    assert len(c) == len(h.joint_names) and c[0]["multiplier"] == 1.0
    clamped, n = h.clamp(lim[:, 1] + 1.0)
    assert n == h.n_actuators and np.array_equal(clamped, lim[:, 1])
    with pytest.raises(ValueError, match="16 actuators"):
        h.reference_positions(np.zeros(3))


def test_hand_from_urdf_and_unknown_name(root):
    urdfs = sorted((root / "hand-plugins/urdf").rglob("*.urdf"))
    assert urdfs
    h = synhand.hand(urdfs[0])
    assert h.n_actuators > 0
    with pytest.raises(synhand.ConfigError, match="unknown hand"):
        synhand.hand("no-such-hand")
