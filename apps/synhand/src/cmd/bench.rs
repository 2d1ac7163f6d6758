//! `synhand bench`: the hot paths, timed.

use synhand_core::Error;

/// Time the hot paths (build with --release).
#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Fewer iterations (a smoke run).
    #[arg(long)]
    pub quick: bool,
    /// Only the grasp-analysis figures.
    #[arg(long)]
    pub grasp_only: bool,
    /// Only the hand-keypoints figures.
    #[arg(long)]
    pub keypoints_only: bool,
    /// Only the mapping figures: the linear pipeline steps, the Eq. 19 encode and the
    /// virtual-sphere step on every shipped hand.
    #[arg(long)]
    pub mapping_only: bool,
    /// Only the GPLVM figures: decode, and (without --quick) whole fits at 117, 330, 477 and
    /// 1,089 rows beside a GEMM of the same size.
    #[arg(long)]
    pub gplvm_only: bool,
    /// Only the EMG-LTI figures: identification (with its scaling in the samples), order
    /// selection, the controller's design, the streaming step.
    #[arg(long)]
    pub emg_only: bool,
    /// Also write the landmark frames the keypoints figures are timed on (CSV: `t`, then the
    /// `keypoints` source's 63 inputs), so another tool can be timed on the same frames.
    #[arg(long)]
    pub frames_out: Option<std::path::PathBuf>,
    #[arg(long)]
    pub json: bool,
}

impl BenchArgs {
    /// `synhand bench`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            quick,
            grasp_only,
            keypoints_only,
            mapping_only,
            emg_only,
            gplvm_only,
            frames_out,
            json,
        } = self;
        if let Some(path) = &frames_out {
            write_keypoint_frames(&reg, path)?;
        }
        let r = if grasp_only {
            crate::bench::run_grasp(&reg, quick)?
        } else if keypoints_only {
            crate::bench::run_keypoints(&reg, quick)?
        } else if mapping_only {
            crate::bench::run_mapping(&reg, quick)?
        } else if gplvm_only {
            crate::bench::run_gplvm(quick)?
        } else if emg_only {
            crate::bench::run_emg(quick)?
        } else {
            crate::bench::run(&reg, quick)?
        };
        if json {
            super::print_json(&r);
        } else {
            println!(
                "machine: {} ({} cores), {} build",
                r.machine, r.cores, r.profile
            );
            for f in &r.figures {
                println!(
                    "  {:<90} median {:>9.1} ns  min {:>9.1} ns",
                    f.name, f.median_ns, f.min_ns
                );
            }
        }
        Ok(())
    }
}

/// `--frames-out`: the keypoints figures' frames, as `synhand map` and `synhand send --keypoints`
/// read them (at the shipped keypoints configs' 30 Hz).
fn write_keypoint_frames(
    reg: &synhand_core::Registry,
    path: &std::path::Path,
) -> Result<(), Error> {
    use std::fmt::Write as _;
    use synhand_core::{Section, SectionKind, SynergySource};
    let para = reg.build_hand(&Section::named(SectionKind::Source, "paradigmatic"))?;
    let mut src = synhand_keypoints::KeypointsSource::new(
        &para,
        &synhand_keypoints::KeypointsParams::default(),
    )?;
    let frames = crate::bench::keypoint_frames(&mut src)?;
    let mut out = String::from("t");
    for n in src.input_names() {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    for (k, f) in frames.iter().enumerate() {
        let _ = write!(out, "{}", k as f64 / 30.0);
        for v in f {
            let _ = write!(out, ",{v:?}");
        }
        out.push('\n');
    }
    synhand_core::output::write_atomic(path, out)
}
