//! Any bytes as a URDF: loaded as a hand; a loaded hand must have finite kinematics at its
//! mid posture. A panic, a stack overflow or an abort is a bug.
#![no_main]
use libfuzzer_sys::fuzz_target;
use synhand_core::HandKinematics;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = std::path::Path::new("fuzz.urdf");
    let Ok(t) = synhand_hand_urdf::tree_from_urdf(text, path, &Default::default()) else { return };
    let q: Vec<f64> = t
        .actuators()
        .iter()
        .map(|a| {
            let m = 0.5 * (a.limits[0] + a.limits[1]);
            if m.is_finite() { m } else { 0.0 }
        })
        .collect();
    let mut p = vec![synhand_core::nalgebra::Point3::origin(); t.reference_points().len()];
    if t.reference_positions(&q, &mut p).is_ok() {
        assert!(p.iter().all(|x| x.coords.iter().all(|v| v.is_finite())));
    }
});
