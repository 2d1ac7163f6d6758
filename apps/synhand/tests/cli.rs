//! The `synhand` binary end to end.

use std::path::PathBuf;
use std::process::{Command, Output};

fn synhand(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_synhand"))
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = synhand(args);
    assert!(
        o.status.success(),
        "synhand {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synhand-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn hands_lists_every_registered_plugin() {
    let out = ok(&["hands"]);
    for n in [
        "allegro",
        "leap",
        "shadow",
        "dclaw",
        "barrett",
        "paradigmatic",
        "xu-prosthetic",
        "urdf",
        "dynamic",
        "pca",
        "santello",
        "identity",
        "joint-to-joint",
        "xu2015",
    ] {
        assert!(out.contains(n), "{n} missing from:\n{out}");
    }
}

#[test]
fn hand_show_works_on_every_shipped_hand_a_urdf_path_and_a_config() {
    for h in [
        "allegro",
        "leap",
        "shadow",
        "dclaw",
        "barrett",
        "paradigmatic",
        "dlr-hit2",
        "modular",
        "xu-prosthetic",
    ] {
        let v: serde_json::Value =
            serde_json::from_str(&ok(&["hand", "show", h, "--json"])).unwrap();
        assert!(!v["actuators"].as_array().unwrap().is_empty(), "{h}");
    }
    let out = ok(&[
        "hand",
        "show",
        "hand-plugins/urdf/models/leap/leap_hand_right.urdf",
    ]);
    assert!(out.contains("thumb_tip_head"), "{out}");
    let out = ok(&["hand", "show", "apps/synhand/configs/demo.toml"]);
    assert!(
        out.contains("joint_12.0") && out.contains("q = 0 lies outside the limits"),
        "{out}"
    );
    let out = ok(&["hand", "show", "xu-prosthetic"]);
    assert!(
        out.contains("I_dip") && out.contains("= 1 * I_pip + 0"),
        "{out}"
    );
}

#[test]
fn fit_then_eval_a_saved_model() {
    let d = tmp("fit");
    let model = d.join("pca.json");
    let cfg = d.join("c.toml");
    std::fs::write(&cfg, "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\ncomponents = 2\ncentre = \"midpoint\"\nsets = [1, 2]\n").unwrap();
    let fit: serde_json::Value = serde_json::from_str(&ok(&[
        "fit",
        cfg.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    let eta = fit["fit"]["eta"].as_f64().unwrap();
    assert!((eta - 0.7237).abs() < 5e-4, "{eta}");
    assert_eq!(
        fit["fit"]["singular_values_rad"].as_array().unwrap().len(),
        13
    );
    assert_eq!(fit["fit"]["errors"].as_array().unwrap().len(), 15);
    let xi_fit = fit["fit"]["xi_rad"].as_f64().unwrap();
    let ev: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        model.to_str().unwrap(),
        "--data",
        "xu2015",
        "--sets",
        "1,2",
        "--json",
    ]))
    .unwrap();
    assert_eq!(ev["postures"], 15);
    assert!((ev["xi_rad"].as_f64().unwrap() - xi_fit).abs() < 1e-12);
    assert_eq!(ev["errors"].as_array().unwrap().len(), 15);
    // constrained decode on the whole table
    let ev: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        cfg.to_str().unwrap(),
        "--data",
        "xu2015",
        "--within-limits",
        "--json",
    ]))
    .unwrap();
    assert_eq!(ev["within_limits"], true);
    assert_eq!(ev["postures"], 18);
}

#[test]
fn map_writes_commands_within_limits() {
    let d = tmp("map");
    let inputs = d.join("in.csv");
    let mut s = String::from("t,z1,z2\n");
    for i in 0..100 {
        s.push_str(&format!(
            "{},{},{}\n",
            i as f64 * 1e-3,
            (i as f64 * 0.1).sin(),
            0.5
        ));
    }
    std::fs::write(&inputs, s).unwrap();
    let out = d.join("cmd.csv");
    ok(&[
        "map",
        "apps/synhand/configs/demo.toml",
        "--input",
        inputs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap();
    assert!(head.starts_with("step,t,joint_0.0,"), "{head}");
    assert_eq!(lines.count(), 100);
    // a bad inputs file names the file and the column
    std::fs::write(&inputs, "z1,zz\n0,0\n").unwrap();
    let o = synhand(&[
        "map",
        "apps/synhand/configs/demo.toml",
        "--input",
        inputs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("in.csv") && e.contains("no column `z2`"), "{e}");
    std::fs::write(&inputs, "z1,z2\n0,nan\n").unwrap();
    let o = synhand(&[
        "map",
        "apps/synhand/configs/demo.toml",
        "--input",
        inputs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("data row 1: input 1 (z2) is not finite"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn demo_runs_on_shipped_defaults() {
    let d = tmp("demo");
    let v: serde_json::Value =
        serde_json::from_str(&ok(&["demo", "-o", d.to_str().unwrap(), "--json"])).unwrap();
    assert_eq!(v["target_hand"], "allegro_right");
    assert_eq!(v["max_limit_violation"], 0.0);
    assert_eq!(v["steps"], 6750);
    assert!(d.join("commands.csv").exists());
}

#[test]
fn check_prints_the_resolved_config_and_bad_configs_fail_with_their_line() {
    let out = ok(&["check", "apps/synhand/configs/santello-allegro.toml"]);
    assert!(
        out.contains("components = 2") && out.contains("rate_hz = 1000.0"),
        "{out}"
    );
    let o = synhand(&["check", "tests/fixtures/configs/bad/unknown-hand.toml"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("unknown-hand.toml:8:8: field `target.hand`"),
        "{e}"
    );
}

#[test]
fn bench_quick_prints_its_figures() {
    let out = ok(&["bench", "--quick", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let figs = v["figures"].as_array().unwrap();
    assert_eq!(figs.len(), 33);
    // Issue 23's controller-design row, with its problem's sizes.
    assert!(figs.iter().any(|f| f["name"]
        .as_str()
        .unwrap()
        .starts_with("emg-lti controller design: d2c + pole placement + G")
        && f["problem"]["order"] == 8));
    // The virtual-sphere step on every shipped hand, each with its problem's sizes.
    let vs: Vec<&serde_json::Value> = figs
        .iter()
        .filter(|f| {
            f["name"]
                .as_str()
                .unwrap()
                .starts_with("virtual-sphere step")
        })
        .collect();
    assert_eq!(vs.len(), 7);
    assert!(vs
        .iter()
        .all(|f| f["problem"]["target_points"].as_u64().unwrap() >= 3));
    assert!(figs.iter().all(|f| f["median_ns"].as_f64().unwrap() > 0.0));
    assert!(figs
        .iter()
        .any(|f| f["name"].as_str().unwrap().starts_with("squeeze:")));
    assert!(figs.iter().any(|f| f["name"]
        .as_str()
        .unwrap()
        .starts_with("limit-constrained encode")));
    assert!(figs.iter().any(|f| f["name"]
        .as_str()
        .unwrap()
        .starts_with("runtime: one node cycle")));
    assert!(figs.iter().any(|f| f["name"]
        .as_str()
        .unwrap()
        .starts_with("vector retargeting")));
    let frames =
        std::env::temp_dir().join(format!("synhand-cli-frames-{}.csv", std::process::id()));
    let kp = ok(&[
        "bench",
        "--quick",
        "--keypoints-only",
        "--json",
        "--frames-out",
        frames.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&kp).unwrap();
    assert_eq!(v["figures"].as_array().unwrap().len(), 4);
    // the frames the figures are timed on, as `synhand map` reads them (for timing other tools)
    let text = std::fs::read_to_string(&frames).unwrap();
    assert_eq!(text.lines().count(), 301);
    assert!(text.starts_with("t,wrist_x,wrist_y,wrist_z,thumb_cmc_x"));
    let cmds = frames.with_extension("out.csv");
    ok(&[
        "map",
        "apps/synhand/configs/keypoints-allegro-vector.toml",
        "--input",
        frames.to_str().unwrap(),
        "-o",
        cmds.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_to_string(&cmds).unwrap().lines().count(), 301);
}

#[test]
fn grasp_analyze_reports_quality_and_the_squeeze_verdict_and_draws_it() {
    let dir = std::env::temp_dir().join(format!("synhand-cli-grasp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("tripod.svg");
    let out = ok(&[
        "grasp",
        "analyze",
        "apps/synhand/configs/muscle-shadow-can-0.2kg.toml",
        "--grasp",
        "tripod",
        "--json",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["contacts"].as_array().unwrap().len() >= 2, "{out}");
    assert!(v["quality"]["force_closure"].is_boolean());
    assert_eq!(v["g"].as_array().unwrap().len(), 6);
    let sq = &v["squeeze"];
    assert!(sq["holds"].is_boolean());
    assert!(sq["holds"].as_bool().unwrap() || sq["reason"].is_string());
    let pic = std::fs::read_to_string(&svg).unwrap();
    assert!(
        pic.starts_with("<svg") && pic.contains("closure"),
        "{}",
        &pic[..200.min(pic.len())]
    );
    // Qhull's whole hull gives the same ε (here 0: this closing touches with four contacts that
    // are not force closure; the unit tests compare positive values on 300 random grasps).
    let q = ok(&[
        "grasp",
        "analyze",
        "apps/synhand/configs/muscle-shadow-can-0.2kg.toml",
        "--grasp",
        "tripod",
        "--json",
        "--qhull",
    ]);
    let q: serde_json::Value = serde_json::from_str(&q).unwrap();
    let (e, eq) = (&v["quality"]["epsilon_l1"], &q["quality"]["epsilon_l1"]);
    assert_eq!(eq["method"], "qhull");
    assert_eq!(e["method"], "inner polytope");
    assert!(
        (e["value"].as_f64().unwrap() - eq["value"].as_f64().unwrap()).abs() < 1e-9,
        "{e} {eq}"
    );
    // Without a grasp or contacts it says what it needs.
    let o = synhand(&[
        "grasp",
        "analyze",
        "apps/synhand/configs/muscle-shadow-can-0.2kg.toml",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--grasp NAME"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn grasp_analyze_takes_the_object_from_a_file_and_names_its_bad_field() {
    let dir = std::env::temp_dir().join(format!("synhand-cli-object-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The config's can, with no mass: nothing to squeeze against.
    let light = dir.join("can-no-mass.toml");
    std::fs::write(
        &light,
        "[object]\nshape = \"cylinder\"\nradius = 0.033\nheight = 0.115\nxyz = [0.092, 0.041, 0.369]\nrpy = [-1.5707963267948966, 0.0, 0.0]\n",
    )
    .unwrap();
    let args = |object: &std::path::Path| {
        vec![
            "grasp".to_string(),
            "analyze".into(),
            "apps/synhand/configs/muscle-shadow-can-0.2kg.toml".into(),
            "--grasp".into(),
            "tripod".into(),
            "--object".into(),
            object.to_str().unwrap().into(),
            "--json".into(),
        ]
    };
    let a: Vec<String> = args(&light);
    let out = ok(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["contacts"].as_array().unwrap().len() >= 2, "{out}");
    assert!(v["squeeze"].is_null(), "no mass, no squeeze: {out}");
    // A bad radius is refused, naming the object file, its line and the field.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[object]\nshape = \"sphere\"\nradius = -0.01\n").unwrap();
    let a: Vec<String> = args(&bad);
    let o = synhand(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("object.radius"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn play_reports_each_close_until_contact_grasp_in_json() {
    let dir = std::env::temp_dir().join(format!("synhand-cli-play-{}", std::process::id()));
    let out = ok(&[
        "play",
        "apps/synhand/programs/muscle-close-on-can.toml",
        "--config",
        "apps/synhand/configs/muscle-shadow-can-0.2kg.toml",
        "-o",
        dir.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let c = &v["contacts"][0];
    assert_eq!(c["touched"].as_array().unwrap().len(), 3, "{out}");
    let g = &c["grasp"];
    assert!(
        g["force_closure"].is_boolean()
            && g["epsilon_l1"].is_number()
            && g["sigma_min_g"].is_number(),
        "{out}"
    );
    // The can's mass makes the step squeeze; this grasp cannot hold it, and says why.
    assert_eq!(g["squeeze"]["holds"], false);
    assert!(g["squeeze"]["reason"]
        .as_str()
        .unwrap()
        .contains("cannot hold"));
    assert!(dir.join("commands.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hands_render_to_svg() {
    let d = tmp("render");
    let f = d.join("allegro.svg");
    ok(&[
        "hand",
        "show",
        "allegro",
        "--render",
        f.to_str().unwrap(),
        "--posture",
        "midpoint",
        "--view",
        "-40,10",
    ]);
    let svg = std::fs::read_to_string(&f).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.matches("stroke-linecap").count() >= 16,
        "{}",
        &svg[..200.min(svg.len())]
    );
    assert_eq!(svg.matches("<circle").count(), 4, "one dot per fingertip");
    let sheet = d.join("sheet.svg");
    ok(&[
        "hand",
        "sheet",
        "paradigmatic",
        "leap",
        "dclaw",
        "-o",
        sheet.to_str().unwrap(),
    ]);
    let svg = std::fs::read_to_string(&sheet).unwrap();
    assert!(svg.contains(">paradigmatic</text>") && svg.contains(">dclaw</text>"));
    // a joint-space hand (a posture table's columns) has nothing to draw
    std::fs::write(d.join("t.csv"), "a,b\n0.1,0.2\n0.3,0.1\n0.2,0.4\n").unwrap();
    let cfg = d.join("table.toml");
    std::fs::write(
        &cfg,
        "[source]\nhand = \"table\"\ntable = \"t.csv\"\n[synergy]\nmethod = \"pca\"\ndataset = \"t.csv\"\ncomponents = 1\n",
    )
    .unwrap();
    let o = synhand(&[
        "hand",
        "show",
        cfg.to_str().unwrap(),
        "--render",
        f.to_str().unwrap(),
    ]);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no geometry to draw")
    );
}

#[test]
fn play_writes_commands_and_one_picture_per_step() {
    let d = tmp("play");
    let out = ok(&[
        "play",
        "apps/synhand/programs/reach-to-grasp.toml",
        "--config",
        "apps/synhand/configs/xu-leap.toml",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert!(out.contains("5 steps, 3800 samples"), "{out}");
    let csv = std::fs::read_to_string(d.join("commands.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3801);
    let svg = std::fs::read_to_string(d.join("steps.svg")).unwrap();
    for t in [
        "1. open",
        "2. grasp cup",
        "3. wait",
        "4. grasp tennis_ball",
        "5. open",
    ] {
        assert!(svg.contains(t), "{t}");
    }
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        "[[step]]\nkind = \"grasp\"\ngrasp = \"frisbee\"\nduration = 1.0\n",
    )
    .unwrap();
    let o = synhand(&[
        "play",
        bad.to_str().unwrap(),
        "--config",
        "apps/synhand/configs/demo.toml",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("bad.toml:1: step 1: field `grasp`: unknown grasp `frisbee`"),
        "{e}"
    );
}

#[test]
fn compare_prints_pca_and_gplvm_side_by_side() {
    let out = ok(&[
        "compare",
        "apps/synhand/configs/synergies/xu-pca-sets1.toml",
        "apps/synhand/configs/synergies/xu-gplvm-sets1.toml",
        "--data",
        "xu2015",
        "--sets",
        "1",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (p, g) = (
        v[0]["xi_deg"].as_f64().unwrap(),
        v[1]["xi_deg"].as_f64().unwrap(),
    );
    assert_eq!(v[0]["method"], "pca");
    assert_eq!(v[1]["method"], "gplvm");
    assert!(g <= 0.5 * p, "{g} vs {p}");
    assert_eq!(v[1]["errors_deg"].as_array().unwrap().len(), 9);
}

#[test]
fn a_table_hand_fits_synergies_to_a_recording_without_a_hand_model() {
    let d = tmp("table");
    let csv = d.join("glove.csv");
    let mut s = String::from("t,A,B,C,D\n");
    for i in 0..200 {
        let t = i as f64 * 0.05;
        s.push_str(&format!(
            "{t},{},{},{},{}\n",
            t.sin(),
            0.5 * t.sin() + 0.1 * (3.0 * t).cos(),
            (0.5 * t).cos(),
            0.2 * t.sin() * t.cos()
        ));
    }
    std::fs::write(&csv, s).unwrap();
    for m in ["pca", "gplvm"] {
        std::fs::write(d.join(format!("{m}.toml")), format!("[source]\nhand = \"table\"\ntable = \"glove.csv\"\n[synergy]\nmethod = \"{m}\"\ndataset = \"glove.csv\"\nevery = 5\n")).unwrap();
    }
    let out = ok(&[
        "compare",
        d.join("pca.toml").to_str().unwrap(),
        d.join("gplvm.toml").to_str().unwrap(),
        "--data",
        csv.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        v[0]["errors_deg"].as_array().unwrap().len(),
        200,
        "evaluated on every row"
    );
    assert!(v[1]["xi_deg"].as_f64().unwrap() < v[0]["xi_deg"].as_f64().unwrap());
    let shown = ok(&["hand", "show", d.join("pca.toml").to_str().unwrap()]);
    assert!(
        shown.contains("hand `table:glove.csv`: 4 actuators"),
        "{shown}"
    );
}

#[test]
fn muscle_solve_reports_binding_constraints_and_grasps_export_33_postures() {
    let out = ok(&["muscle", "solve", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["violations"], 0);
    assert!(!v["binding"].as_array().unwrap().is_empty());
    assert_eq!(v["matrix_rad"].as_array().unwrap().len(), 22);
    let d = tmp("grasps");
    ok(&["muscle", "grasps", "-o", d.to_str().unwrap()]);
    let csv = std::fs::read_to_string(d.join("grasps.csv")).unwrap();
    assert_eq!(csv.lines().count(), 34, "a header and 33 grasps");
    assert!(csv
        .lines()
        .nth(14)
        .unwrap()
        .starts_with("14,tripod,1,0.25,1,1,0.2,"));
    let svg = std::fs::read_to_string(d.join("grasps.svg")).unwrap();
    assert!(svg.contains("14. Tripod"));
}

#[test]
fn muscle_scenes_touch_the_can_with_the_intended_digits_and_grasp_runs_a_request() {
    let d = tmp("scenes");
    let out = ok(&["muscle", "scenes", "--json", "-o", d.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5);
    for r in runs {
        assert_eq!(r["success"], true, "{r}");
        assert_eq!(r["touched"], r["expected"]);
    }
    let svg = std::fs::read_to_string(d.join("scenes.svg")).unwrap();
    assert!(svg.contains("tripod-without-index: ok") && svg.contains("stroke=\"#999\""));
    // A request of its own: the tripod with thumb + middle at the scenes' can.
    let out = ok(&[
        "muscle",
        "grasp",
        "tripod",
        "--contact",
        "thumb,middle",
        "--at",
        "70,80,30",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        v["runs"][0]["touched"],
        serde_json::json!(["thumb", "middle"])
    );
    // Bad input names its flag.
    for (args, want) in [
        (
            vec![
                "muscle",
                "grasp",
                "--scene",
                "tripod",
                "--contact",
                "thumb,pinky",
            ],
            "--contact: `pinky` is not a digit",
        ),
        (
            vec![
                "muscle",
                "grasp",
                "--parameters",
                "1,0,1,1",
                "--at",
                "70,80,30",
            ],
            "expected 5 comma-separated numbers",
        ),
        (vec!["muscle", "grasp", "tripod"], "--scene ID or --at"),
        (vec!["muscle", "grasp", "tripod", "--at", "0,0,0"], "cuts"),
        (
            vec!["muscle", "grasp", "tripple", "--at", "70,80,30"],
            "unknown grasp `tripple`",
        ),
    ] {
        let o = synhand(&args);
        assert!(!o.status.success(), "{args:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(want), "{args:?}: {e}");
    }
}

#[test]
fn grasp_net_generates_trains_evaluates_predicts_and_reaches() {
    let dir = tmp("grasp-net");
    // generate: the posture table and one picture per set
    let out = ok(&["grasp-net", "generate", "-o", dir.to_str().unwrap()]);
    assert!(out.contains("training   48 grasps"), "{out}");
    let csv = std::fs::read_to_string(dir.join("grasps.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 36 + 48 + 8);
    assert!(csv.lines().next().unwrap().contains("thumb_base"));
    assert!(std::fs::read_to_string(dir.join("held-out.svg"))
        .unwrap()
        .contains("<svg"));
    // train: a model that evaluate and predict read back
    let model = dir.join("net.json");
    let out = ok(&[
        "grasp-net",
        "train",
        "--seed",
        "3",
        "-o",
        model.to_str().unwrap(),
    ]);
    assert!(
        out.contains("Eq. 3") && out.contains("cylinder-7.64cm-precision"),
        "{out}"
    );
    let svg = dir.join("fig6.svg");
    let out = ok(&[
        "grasp-net",
        "evaluate",
        "--model",
        model.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
        "--json",
    ]);
    // the paper's Fig. 6: each held-out object's generated grasp beside the net's
    let pic = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(pic.matches(": net</text>").count(), 8);
    assert_eq!(pic.matches(": generated</text>").count(), 8);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["objects"].as_array().unwrap().len(), 8);
    assert!(v["mean_e_deg"].as_f64().unwrap() < 3.0);
    let out = ok(&[
        "grasp-net",
        "predict",
        "--diameter",
        "0.05",
        "--cylinder",
        "--precision",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["posture_rad"].as_array().unwrap().len(), 15);
    assert!(v["e_deg"].as_f64().unwrap() < 5.0, "{v}");
    // outside the training sizes: a clear refusal
    let o = synhand(&["grasp-net", "predict", "--diameter", "0.3"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside the sizes the net was trained on"));
    // reach: 6 s at the config's 100 Hz onto the Shadow hand, within its limits, smooth
    let traj = dir.join("reach.csv");
    ok(&[
        "grasp-net",
        "reach",
        "--config",
        "apps/synhand/configs/grasp-net-shadow.toml",
        "--diameter",
        "0.05",
        "--precision",
        "-o",
        traj.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&traj).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(&head[..4], ["t", "alpha1", "alpha2", "alpha3"]);
    assert!(head.contains(&"FFJ3"));
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 601);
    assert_eq!(rows[600][0], 6.0);
    for w in rows.windows(2) {
        for k in 4..head.len() {
            assert!(
                (w[1][k] - w[0][k]).abs() < 0.05,
                "{} jumps at t = {}",
                head[k],
                w[1][0]
            );
        }
    }
}

/// `synhand` with the largest file it may write limited to `bytes` (RLIMIT_FSIZE, with
/// SIGXFSZ ignored so that a write past it fails with EFBIG, as on a full disk).
fn synhand_with_file_limit(args: &[&str], bytes: u64) -> Output {
    use std::os::unix::process::CommandExt;
    let mut c = Command::new(env!("CARGO_BIN_EXE_synhand"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .args(args);
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        c.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    c.output().unwrap()
}

#[test]
fn a_write_that_fails_midway_leaves_the_old_output_whole() {
    let d = tmp("disk-full");
    let inputs = d.join("in.csv");
    let mut s = String::from("z1,z2\n");
    for i in 0..2000 {
        s.push_str(&format!("{},0.5\n", (i as f64 * 0.01).sin()));
    }
    std::fs::write(&inputs, s).unwrap();
    let out = d.join("cmd.csv");
    let old = "step,t,an earlier result that must survive\n";
    std::fs::write(&out, old).unwrap();
    // 2,000 commands of 16 values are ~300 kB; the process may write 4 kB.
    let o = synhand_with_file_limit(
        &[
            "map",
            "apps/synhand/configs/demo.toml",
            "--input",
            inputs.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        4096,
    );
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("cmd.csv") && e.contains("cannot write") && e.contains("unchanged"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), old);
    let left: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left.len(), 2, "a temporary file was left: {left:?}");
    // Without the limit the same command replaces it whole.
    ok(&[
        "map",
        "apps/synhand/configs/demo.toml",
        "--input",
        inputs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 2001);
}

#[test]
fn an_output_that_is_one_of_the_inputs_is_refused() {
    let d = tmp("output-is-input");
    let inputs = d.join("x.csv");
    std::fs::write(&inputs, "z1,z2\n0,0\n").unwrap();
    let o = synhand(&[
        "map",
        "apps/synhand/configs/demo.toml",
        "--input",
        inputs.to_str().unwrap(),
        "-o",
        inputs.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("is also an input"));
    assert_eq!(std::fs::read_to_string(&inputs).unwrap(), "z1,z2\n0,0\n");
    let cfg = d.join("cfg.toml");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/demo.toml")).unwrap();
    std::fs::write(&cfg, &text).unwrap();
    let o = synhand(&["fit", cfg.to_str().unwrap(), "-o", cfg.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("is also an input"));
    assert_eq!(std::fs::read_to_string(&cfg).unwrap(), text);
}

#[test]
fn cli_overrides_and_check_use_the_config_rules() {
    // Every override goes through the field's own check, naming the flag.
    for (args, want) in [
        (
            vec!["run", "apps/synhand/configs/demo.toml", "--rate", "0"],
            "--rate",
        ),
        (
            vec!["run", "apps/synhand/configs/demo.toml", "--rate", "nan"],
            "--rate",
        ),
        (
            vec!["run", "apps/synhand/configs/demo.toml", "--rate", "-1"],
            "--rate",
        ),
        (
            vec![
                "run",
                "apps/synhand/configs/demo.toml",
                "--spin-before",
                "nan",
            ],
            "--spin-before",
        ),
        (
            vec![
                "send",
                "apps/synhand/configs/demo.toml",
                "--sine",
                "1,1",
                "--duration",
                "nan",
            ],
            "--duration",
        ),
        (
            vec![
                "send",
                "apps/synhand/configs/demo.toml",
                "--sine",
                "1,1",
                "--duration",
                "-1",
            ],
            "--duration",
        ),
    ] {
        let o = synhand(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(
            e.contains(want) && e.contains("expected a number from"),
            "{args:?}: {e}"
        );
    }
    // `check` refuses what `run` or `sim-hand` would.
    let d = tmp("check-runtime");
    let demo =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/demo.toml")).unwrap();
    for (extra, want) in [
        (
            "[runtime]\nsafe_posture = [0.1, 0.2]\n",
            "runtime.safe_posture",
        ),
        (
            "[runtime]\nsafe_posture = [nan, 0.2]\n",
            "runtime.safe_posture",
        ),
        ("[sim]\ninitial = [nan]\n", "sim.initial"),
        ("[sim]\ninitial = [0.1]\n", "sim.initial"),
        (
            "[runtime.services]\ncommand = \"synhand/allegro/input\"\n",
            "runtime.services.command",
        ),
        (
            "[runtime.services]\nstatus = \"\"\n",
            "runtime.services.status",
        ),
    ] {
        let f = d.join("c.toml");
        std::fs::write(&f, format!("{demo}\n{extra}")).unwrap();
        let o = synhand(&["check", f.to_str().unwrap()]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "check passed {extra}");
        assert!(e.contains(want) && e.contains("c.toml:"), "{extra}: {e}");
    }
    // `status` without a node fails and says so.
    let o = synhand(&[
        "status",
        "apps/synhand/configs/demo.toml",
        "--prefix",
        "nobody-runs-this",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no node is running"));
}

#[test]
fn eval_reads_every_model_fit_saves_and_nan_never_reaches_a_message() {
    let d = tmp("eval-gplvm");
    let cfg = d.join("g.toml");
    std::fs::write(
        &cfg,
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"gplvm\"\ndataset = \"xu2015\"\niterations = 20\n",
    )
    .unwrap();
    let model = d.join("g.json");
    ok(&["fit", cfg.to_str().unwrap(), "-o", model.to_str().unwrap()]);
    let out = ok(&["eval", model.to_str().unwrap(), "--data", "xu2015"]);
    assert!(out.contains("xi ="), "{out}");
    // NaN is refused where it enters, naming the argument.
    for (args, flag) in [
        (
            vec!["muscle", "grasp", "--scene", "tripod", "--at", "nan,0,0"],
            "--at",
        ),
        (
            vec![
                "synergy-map",
                "apps/synhand/configs/demo.toml",
                "--qh",
                "nan",
            ],
            "--qh",
        ),
        (vec!["grasp", "scenes", "--mass", "nan"], "--mass"),
        (
            vec!["grasp-net", "predict", "--diameter", "inf"],
            "--diameter",
        ),
    ] {
        let o = synhand(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(
            e.contains(flag) && (e.contains("finite") || e.contains("positive")),
            "{args:?}: {e}"
        );
        assert!(!e.contains("inf mm") && !e.contains("NaN mm"), "{e}");
    }
}

#[test]
fn map_reads_headerless_inputs_and_honours_a_t_column() {
    let d = tmp("map-t");
    let out = d.join("cmd.csv");
    let run = |text: &str| {
        let f = d.join("in.csv");
        std::fs::write(&f, text).unwrap();
        synhand(&[
            "map",
            "apps/synhand/configs/demo.toml",
            "--input",
            f.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--json",
        ])
    };
    // Headerless, inputs in the source's order.
    let o = run("0.1,0.2\n0.3,0.4\n");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["steps"], 2);
    assert_eq!(v["input_times"], false);
    // Headerless with t first; the commands carry the input's times (the demo runs at 1 kHz).
    let o = run("5.000,0.1,0.2\n5.001,0.3,0.4\n5.002,0.3,0.4\n");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.lines().nth(3).unwrap().starts_with("2,5.002000,"),
        "{text}"
    );
    // A t that does not rise by the pipeline's period is refused, naming the line.
    let o = run("t,z1,z2\n0,0,0\n0.01,0,0\n");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("line 3") && e.contains("rate_hz"),
        "{e}"
    );
    // A headerless row of the wrong width says what it expected.
    let o = run("0.1,0.2,0.3,0.4\n");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("no header, and 4 columns"),
        "{e}"
    );
}

/// Every subcommand that prints results prints JSON that parses with `--json` (the daemons
/// `run` and `sim-hand` report on stderr; `send` needs a node; `status` prints its JSON even
/// when no node runs, then fails).
#[test]
fn every_json_output_parses() {
    let d = tmp("json");
    let o = |name: &str| d.join(name).to_str().unwrap().to_string();
    let inputs = d.join("in.csv");
    std::fs::write(&inputs, "z1,z2\n0,0\n0.1,0.2\n").unwrap();
    let model = o("model.json");
    let cases: Vec<Vec<String>> = vec![
        vec!["hands".into()],
        vec!["hand".into(), "show".into(), "allegro".into()],
        vec![
            "hand".into(),
            "sheet".into(),
            "allegro".into(),
            "leap".into(),
            "-o".into(),
            o("sheet.svg"),
        ],
        vec!["check".into(), "apps/synhand/configs/demo.toml".into()],
        vec![
            "fit".into(),
            "apps/synhand/configs/demo.toml".into(),
            "-o".into(),
            model.clone(),
        ],
        vec![
            "eval".into(),
            model.clone(),
            "--data".into(),
            "xu2015".into(),
        ],
        vec![
            "compare".into(),
            "apps/synhand/configs/demo.toml".into(),
            "--data".into(),
            "xu2015".into(),
        ],
        vec![
            "map".into(),
            "apps/synhand/configs/demo.toml".into(),
            "--input".into(),
            inputs.to_str().unwrap().into(),
            "-o".into(),
            o("cmd.csv"),
        ],
        vec![
            "synergy-map".into(),
            "apps/synhand/configs/mapping/dlr-hit2-virtual-sphere.toml".into(),
        ],
        vec![
            "play".into(),
            "apps/synhand/programs/reach-to-grasp.toml".into(),
            "--config".into(),
            "apps/synhand/configs/demo.toml".into(),
            "-o".into(),
            o("play"),
        ],
        vec!["demo".into(), "-o".into(), o("demo")],
        vec!["muscle".into(), "solve".into()],
        vec!["grasps".into(), "apps/synhand/configs/demo.toml".into()],
        vec!["examples".into(), "-o".into(), o("examples")],
        vec![
            "grasps".into(),
            "apps/synhand/configs/muscle-shadow.toml".into(),
        ],
        vec![
            "emg-lti".into(),
            "synthesize".into(),
            "--order".into(),
            "4".into(),
            "--trials".into(),
            "6".into(),
            "-o".into(),
            o("emg"),
        ],
        vec![
            "grasp-net".into(),
            "predict".into(),
            "--diameter".into(),
            "0.05".into(),
        ],
        vec![
            "grasp-net".into(),
            "reach".into(),
            "--diameter".into(),
            "0.05".into(),
            "-o".into(),
            o("reach.csv"),
        ],
    ];
    for mut args in cases {
        args.push("--json".into());
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let out = ok(&a);
        let v: Result<serde_json::Value, _> = serde_json::from_str(&out);
        assert!(v.is_ok(), "synhand {args:?} printed no JSON: {out}");
    }
    let o = synhand(&[
        "status",
        "apps/synhand/configs/demo.toml",
        "--prefix",
        "nobody-here",
        "--json",
    ]);
    assert!(!o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["status"].is_null(), "{v}");
}

/// The shipped defaults are found from any working directory, not only the repository root.
#[test]
fn shipped_defaults_work_from_another_directory() {
    let d = tmp("elsewhere");
    for args in [
        vec!["examples", "-o", "pictures", "--json"],
        vec![
            "grasp-net",
            "reach",
            "--diameter",
            "0.05",
            "-o",
            "reach.csv",
            "--json",
        ],
        vec!["demo", "-o", "demo", "--json"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
            .current_dir(&d)
            .args(&args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "synhand {args:?} from {}: {}",
            d.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(serde_json::from_slice::<serde_json::Value>(&o.stdout).is_ok());
    }
    assert!(d.join("pictures/reach-to-grasp-allegro.svg").exists());
    assert!(d.join("reach.csv").exists() && d.join("demo/commands.csv").exists());
}

/// `check` shows the rows a by-role joint-to-joint mapping inferred (text and JSON).
#[test]
fn check_lists_the_joints_paired_by_role() {
    let text = ok(&["check", "apps/synhand/configs/mapping/shadow-by-role.toml"]);
    assert!(text.contains("# joints paired by role"), "{text}");
    let out = ok(&[
        "check",
        "apps/synhand/configs/mapping/shadow-by-role.toml",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = v["joint_roles"].as_array().unwrap();
    assert_eq!(rows.len(), 20);
    assert!(rows
        .iter()
        .any(|r| r["source"] == "index_PIP_flex" && r["target"] == "FFJ2"));
    let table = ok(&["check", "apps/synhand/configs/demo.toml", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&table).unwrap();
    assert!(v["joint_roles"].is_null(), "a written table infers nothing");
}
