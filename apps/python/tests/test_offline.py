"""Grasp programs played offline to arrays, the grasp library, the fidelity report."""

import subprocess

import numpy as np

import synhand


def test_play_equals_cli_play(tmp_path, root, synhand_cli):
    program = root / "apps/synhand/programs/reach-to-grasp.toml"
    config = root / "apps/synhand/configs/demo.toml"
    r = synhand.play(program, config)
    n, m = r["commands"].shape
    assert m == len(r["actuator_names"]) and r["source_postures"].shape[0] == n
    assert r["t"].shape == (n,) and r["steps"][-1]["end"] == n - 1
    assert all(s["target_error"] < 1e-9 for s in r["steps"])
    subprocess.run([synhand_cli, "play", str(program), "--config", str(config), "-o", str(tmp_path)],
                   check=True, cwd=tmp_path, stdout=subprocess.DEVNULL)
    cli = np.loadtxt(tmp_path / "commands.csv", delimiter=",", skiprows=1)[:, 2:]
    assert np.array_equal(cli, r["commands"])


def test_grasps_and_contacts(root):
    lib = synhand.grasps(synhand.Config.shipped("demo"))
    assert "open" in lib and all(v.shape == (2,) for v in lib.values())
    # the muscle model's taxonomy, and a close-until-contact program on an object
    r = synhand.play(root / "apps/synhand/programs/muscle-close-on-can.toml", synhand.Config.shipped("muscle-shadow-can"))
    assert r["contacts"], "the program closes on the can"
    touched = r["contacts"][0]["touched"]
    assert len(touched) >= 2


def test_fidelity_report_is_a_dict():
    rep = synhand.fidelity(synhand.Config.shipped("mapping/dlr-hit2-virtual-sphere"), synergies=2)
    assert rep["target_hand"] and rep["mapping"] == "virtual-sphere"
    assert len(rep["trajectories"]) == 3
    for t in rep["trajectories"]:
        assert np.isfinite(t["linear_velocity_angle_deg"])
