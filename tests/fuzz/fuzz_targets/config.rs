//! Any bytes as a config: parsed, and when it parses, built into a pipeline and stepped once.
//! A panic or abort is a bug; every refusal must be an error value.
#![no_main]
use libfuzzer_sys::fuzz_target;

thread_local! {
    static REGISTRY: synhand_core::Registry = synhand::registry();
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(config) = synhand_core::Config::parse(text, "fuzz.toml") else { return };
    REGISTRY.with(|reg| {
        if let Ok(mut p) = synhand_core::Pipeline::from_config(&config, reg) {
            let u = vec![0.1; p.source().input_dim()];
            let mut cmd = vec![0.0; p.target_hand().n_actuators()];
            if p.step(&u, &mut cmd).is_ok() {
                for (v, a) in cmd.iter().zip(p.command_layout()) {
                    assert!(v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1]);
                }
            }
        }
    });
});
