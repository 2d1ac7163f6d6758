//! # synhand (library part of the command line)
//!
//! [`registry`] holds every built-in plugin; the other modules implement the `synhand`
//! subcommands so that tests and other programs can call them too.

pub mod args;
pub mod bench;
pub mod cli;
pub mod cmd;
pub mod demo;
pub mod emg;
pub mod figures;
pub mod grasp;
pub mod grasp_net;
pub mod human_grasps;
pub mod io;
pub mod muscle;
pub mod runtime;
pub mod show;

use synhand_core::Registry;

/// A file shipped in the repository (a config, a program), by its path from the repository root:
/// found from any working directory (the checkout the binary was built from, as
/// `cargo install --path apps/synhand` builds it), or as given when that checkout is gone.
pub fn shipped(rel: &str) -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let p = root.join(rel);
    if p.exists() {
        p.canonicalize().unwrap_or(p)
    } else {
        std::path::PathBuf::from(rel)
    }
}

/// A registry with every plugin that ships with synhand.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_plugin(&synhand_hand_urdf::UrdfHandsPlugin)
        .add_plugin(&synhand_hand_syngrasp::SynGraspHandsPlugin)
        .add_plugin(&synhand_hand_xu_prosthetic::XuProstheticPlugin)
        .add_plugin(&synhand_hand_dynamic::DynamicHandsPlugin)
        .add_plugin(&synhand_hand_table::TableHandPlugin)
        .add_plugin(&synhand_pca::PcaPlugin)
        .add_plugin(&synhand_santello::SantelloPlugin)
        .add_plugin(&synhand_basis::BasisPlugin)
        .add_plugin(&synhand_hand_graspit::GraspitHandsPlugin)
        .add_plugin(&synhand_hand_cyberglove::CyberGlovePlugin)
        .add_plugin(&synhand_joint_map::JointMapPlugin)
        .add_plugin(&synhand_virtual_sphere::VirtualSpherePlugin)
        .add_plugin(&synhand_gplvm::GplvmPlugin)
        .add_plugin(&synhand_muscle::MusclePlugin)
        .add_plugin(&synhand_emg_lti::EmgLtiPlugin)
        .add_plugin(&synhand_grasp_net::GraspNetPlugin)
        .add_plugin(&synhand_keypoints::KeypointsPlugin)
        .add_plugin(&synhand_glove::GlovePlugin);
    r
}
